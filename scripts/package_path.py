"""Makes the built Python package importable for a script run from the clone: build/python (or
$DMPC_PYTHON) goes first on sys.path. A script imports this before `dropout_mpc`."""
import os
import sys

_path = os.environ.get("DMPC_PYTHON") or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "python")
if os.path.isdir(os.path.join(_path, "dropout_mpc")):
    sys.path.insert(0, os.path.abspath(_path))
try:
    import dropout_mpc  # noqa: F401
except ImportError as e:
    sys.exit(f"{os.path.basename(sys.argv[0])}: the Python package dropout_mpc is not built ({e}): run scripts/build.sh")
