"""triaxlab: a virtual triaxial laboratory for rate- and pressure-dependent sand."""


__all__ = ["__version__", "run", "run_batch", "BatchResult", "open_study", "load_protocol", "Result", "fit", "load_fit", "read_lab_data", "InputError", "register_law"]


def __getattr__(name: str):
    # Lazy: `triaxlab --help` must not pay for numpy or h5py (nor for reading the package's metadata).
    if name == "__version__":
        from .version import VERSION

        return VERSION
    if name == "register_law":
        from .laws import register_law

        return register_law
    if name == "run":
        from .api import run

        return run
    if name in ("run_batch", "BatchResult"):
        from . import batch

        return getattr(batch, name)
    if name == "open_study":
        from .study_store import open_study

        return open_study
    if name == "load_protocol":
        from .protocol import load_protocol

        return load_protocol
    if name in ("fit", "load_fit"):
        from . import calibration

        return getattr(calibration, name)
    if name == "InputError":
        from .errors import InputError

        return InputError
    if name == "read_lab_data":
        from .labdata import read_lab_data

        return read_lab_data
    if name == "Result":
        from .result import Result

        return Result
    raise AttributeError(name)
