import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from helpers import write_protocol  # noqa: E402,F401  (fixture)
