"""The laws shipped with triaxlab that live in files of their own: importing this registers them.

(The paper's two, in laws.py, register themselves there.) A new shipped law is its own file and a line here.
"""

from . import tesra  # noqa: F401
