"""pytest configuration: test/ on sys.path, for the shared helper modules (test/_*.py).

pytest runs with --import-mode=importlib and PYTHONSAFEPATH=1 (scripts/test.sh), so the
test folder is not on sys.path; the repository root stays off it (the installed package
is what is tested).
"""

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.append(_HERE)
