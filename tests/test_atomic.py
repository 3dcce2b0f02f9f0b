"""Atomic output: a destination appears whole or not at all, and is never clobbered unasked."""

from __future__ import annotations

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

from triaxlab.atomic import atomic_hdf5, atomic_output, current_umask, remove_stale_parts
from triaxlab.errors import InputError


def test_the_destination_appears_only_when_the_block_succeeds(tmp_path):
    dest = tmp_path / "r.txt"
    with atomic_output(dest) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".r.txt.") and tmp.suffix == ".part"
        tmp.write_text("whole")
        assert not dest.exists()
    assert dest.read_text() == "whole"
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]
    # Follows the umask like any file, not mkstemp's private 0600.
    assert dest.stat().st_mode & 0o777 == 0o666 & ~current_umask()


def test_an_error_in_the_block_leaves_nothing(tmp_path):
    dest = tmp_path / "r.txt"
    with pytest.raises(RuntimeError):
        with atomic_output(dest) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_file_is_kept_unless_overwrite(tmp_path):
    dest = tmp_path / "r.txt"
    dest.write_text("old")
    with pytest.raises(InputError, match="exists already; pass --overwrite") as info:
        with atomic_output(dest) as tmp:
            tmp.write_text("new")
    assert info.value.file == str(dest)
    assert dest.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["r.txt"]
    with atomic_output(dest, overwrite=True) as tmp:
        tmp.write_text("new")
    assert dest.read_text() == "new"


def test_a_file_that_appears_while_the_block_runs_is_not_clobbered(tmp_path):
    dest = tmp_path / "r.txt"
    with pytest.raises(InputError, match="exists already"):
        with atomic_output(dest) as tmp:
            tmp.write_text("mine")
            dest.write_text("theirs")  # another writer, between the check and the rename
    assert dest.read_text() == "theirs"
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]


def test_stale_parts_of_dead_writers_are_removed_and_live_ones_kept(tmp_path):
    dest = tmp_path / "r.h5"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True)
    stale = tmp_path / f".r.h5.{int(dead.stdout)}.abc.part"
    live = tmp_path / f".r.h5.{os.getpid()}.def.part"
    other = tmp_path / f".other.h5.{int(dead.stdout)}.abc.part"
    for p in (stale, live, other):
        p.write_text("x")
    assert remove_stale_parts(dest) == [stale]
    assert live.exists() and other.exists() and not stale.exists()


def test_atomic_hdf5_writes_a_readable_file_or_nothing(tmp_path):
    dest = tmp_path / "r.h5"
    with atomic_hdf5(dest) as f:
        f.create_dataset("x", data=np.arange(5.0))
        assert not dest.exists()
    with h5py.File(dest, "r") as f:
        assert np.array_equal(f["x"][...], np.arange(5.0))
    with pytest.raises(KeyError):
        with atomic_hdf5(tmp_path / "s.h5") as f:
            f.create_dataset("x", data=[1.0])
            raise KeyError("a fault while writing")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.h5"]
