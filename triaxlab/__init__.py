"""triaxlab: a virtual triaxial laboratory for rate- and pressure-dependent sand."""

__version__ = "0.1.0"

__all__ = ["__version__", "run", "load_protocol", "Result"]


def __getattr__(name: str):
    # Lazy: `triaxlab --help` must not pay for numpy or h5py.
    if name == "run":
        from .api import run

        return run
    if name == "load_protocol":
        from .protocol import load_protocol

        return load_protocol
    if name == "Result":
        from .result import Result

        return Result
    raise AttributeError(name)
