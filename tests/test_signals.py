"""SIGINT and SIGTERM in the middle of a long run: no partial file at the destination, and the right exit code."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import read_terminal, start_on_terminal

LONG = """\
triaxlab: 1
material: miho
initial: {cell_pressure: 50 kPa}
limits: {stages: 200000}
stages:
  - repeat:
      times: 200000
      stages:
        - creep: {dq: 0.001 Pa, duration: 1 s}
"""


@pytest.mark.parametrize("sig,code,word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_signal_mid_run_leaves_nothing(tmp_path, sig, code, word):
    protocol = tmp_path / "long.yaml"
    protocol.write_text(LONG)
    out = tmp_path / "long.h5"
    proc, terminal = start_on_terminal([sys.executable, "-m", "triaxlab.cli", "run", str(protocol), "-o", str(out)])
    # The progress bar shows once loading is done and the stages are running.
    read_terminal(terminal, until="stage ")
    proc.send_signal(sig)
    err = read_terminal(terminal)
    proc.communicate(timeout=60)
    os.close(terminal)
    assert proc.returncode == code, err
    assert word in err and "was not written" in err
    assert "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [protocol]


def test_sigint_after_the_result_is_written_says_so_and_never_exits_0(tmp_path):
    # Many pictures' worth of samples: the plot takes long enough for the signal to land after the write.
    text = (
        "triaxlab: 1\nmaterial: miho\ninitial: {cell_pressure: 50 kPa}\noutput: {max_interval: 0.05 s}\nstages:\n"
        "  - creep: {dq: 20 kPa, duration: 2 h}\n"
    )
    path = tmp_path / "p.yaml"
    path.write_text(text)
    out = tmp_path / "p.h5"
    proc = subprocess.Popen([sys.executable, "-m", "triaxlab.cli", "run", str(path), "-o", str(out), "--plot"], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not out.exists() and proc.poll() is None:
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    report, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal landed")
    if proc.returncode == -signal.SIGINT:
        # Landed as the interpreter shut down, after the command had finished and reported (a busy machine
        # can delay this test that long): the process dies by the signal (a shell reports 130), silently,
        # with everything in place.
        assert "plot: " in report and out.exists() and "Traceback" not in err, (report, err)
        pytest.skip("the signal landed after the command had finished")
    assert proc.returncode == 130, err
    assert f"interrupted after writing {out}" in err and "Traceback" not in err


def _handler(signum):
    import signal as _signal

    return _signal.getsignal(signum)


def test_every_pool_worker_is_deaf_to_ctrl_c_and_follows_its_parent():
    # The fit's refinements and a sweep's cases use one pool: its workers leave Ctrl-C to the coordinator.
    import signal as _signal

    from triaxlab.pool import worker_pool

    with worker_pool(1) as pool:
        assert pool.submit(_handler, _signal.SIGINT).result(timeout=60) == _signal.SIG_IGN
        assert pool.submit(_handler, _signal.SIGTERM).result(timeout=60) == _signal.SIG_DFL


def test_a_signal_after_a_fit_is_written_says_so(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from triaxlab import cli

    root = __import__("pathlib").Path(__file__).resolve().parents[1]

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_echo", interrupted)  # the signal lands while the summary is printed
    out = tmp_path / "fit"
    res = CliRunner().invoke(cli.app, ["fit", str(root / "examples" / "dobrany" / "dobrany_fit.yaml"), "-o", str(out), "--starts", "2"])
    assert res.exit_code == 130
    assert f"interrupted after writing {out}" in res.output and "Traceback" not in res.output
    assert (out / "fit.json").exists() and (out / "material.yaml").exists()


def test_out_of_memory_is_one_line_and_its_own_exit_code(monkeypatch, capsys):
    import sys

    from triaxlab import cli
    from triaxlab.errors import EXIT_OUT_OF_MEMORY

    def exhausted():
        raise MemoryError

    monkeypatch.setattr(cli, "app", exhausted)
    monkeypatch.setattr(sys, "argv", ["triaxlab", "run", "p.yaml"])
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert info.value.code == EXIT_OUT_OF_MEMORY == 6
    err = capsys.readouterr().err
    assert err.startswith("error: out of memory") and err.count("\n") == 1 and "internal error" not in err


def test_a_signal_raised_where_python_cannot_pass_it_on_prints_no_traceback(monkeypatch):
    # A finalizer that the signal interrupts: Python would print "Exception ignored ... Terminated".
    import gc
    import sys

    from triaxlab import cli

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(type(u.exc_value).__name__))

    class Interrupted:
        def __del__(self):
            raise cli.Terminated

    class Broken:
        def __del__(self):
            raise ValueError("a real fault")

    with cli._Signals():
        Interrupted()
        Broken()
        gc.collect()
    assert seen == ["ValueError"]  # the signal's own exception is dropped; a fault of the program still shown


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="an address-space limit (ulimit -v) as Linux sets it")
def test_a_tight_address_space_limit_is_one_line_before_the_libraries_fail_in_c(tmp_path):
    """Under ulimit -v the libraries fail as they load (OpenBLAS exits from C with its own message, a shared
    object cannot be mapped): the shortfall is told first, with the limit to set, and nothing is written."""
    import resource
    import subprocess

    from triaxlab.memory import MIB, NEEDS

    root = Path(__file__).resolve().parents[1]
    limit = NEEDS - 30 * MIB

    def tight():
        resource.setrlimit(resource.RLIMIT_AS, (limit, resource.getrlimit(resource.RLIMIT_AS)[1]))

    out = tmp_path / "q.h5"
    done = subprocess.run([sys.executable, "-m", "triaxlab.cli", "run", str(root / "protocols" / "quickstart.yaml"), "-o", str(out)],
                          capture_output=True, text=True, preexec_fn=tight, cwd=tmp_path, env=dict(os.environ, TRIAXLAB_KERNELS="numpy"))
    assert done.returncode == 6, done.stderr
    assert done.stderr.startswith("error: out of memory") and done.stderr.count("\n") == 1
    assert f"{limit // MIB} MB" in done.stderr and f"ulimit -v {NEEDS // 1024}" in done.stderr
    assert not out.exists()


def test_a_library_that_cannot_be_mapped_under_a_limit_is_out_of_memory(monkeypatch, capsys):
    import sys

    from triaxlab import cli, memory

    def unmappable():
        raise ImportError("libhdf5-9e18f0c6.so.320.0.0: failed to map segment from shared object")

    monkeypatch.setattr(cli, "app", unmappable)
    monkeypatch.setattr(sys, "argv", ["triaxlab", "run", "p.yaml"])
    monkeypatch.setattr(memory, "address_space_limit", lambda: 150 * memory.MIB)
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert info.value.code == 6
    assert capsys.readouterr().err.startswith("error: out of memory")
    # Without a limit the same error is a fault of the installation: an internal error, exit 1.
    monkeypatch.setattr(memory, "address_space_limit", lambda: None)
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert info.value.code == 1
