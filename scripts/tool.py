"""Runs one of the package's tools: a report's writer, a plot, the PyTorch interop or a study
script's helper (python/dropout_mpc/tools/NAME.py), with the built package (build/python, or
$DMPC_PYTHON) first on sys.path.

    /usr/bin/python3 scripts/tool.py NAME ARGS...      e.g. tool.py plot_run results/parking
    /usr/bin/python3 scripts/tool.py --list

The same as PYTHONPATH=build/python /usr/bin/python3 -m dropout_mpc.tools.NAME ARGS...
"""
import os
import runpy
import sys

path = os.environ.get("DMPC_PYTHON") or os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "..", "build", "python"
)
sys.path.insert(0, os.path.abspath(path))
try:
    import dropout_mpc.tools as tools
except ImportError as e:
    sys.exit(f"tool.py: the Python package dropout_mpc is not built ({e}): run scripts/build.sh")
here = os.path.dirname(tools.__file__)
names = sorted(
    f[:-3] for f in os.listdir(here) if f.endswith(".py") and f[0] != "_" and os.path.exists(os.path.join(here, f))
)
if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help", "--list"):
    print("\n".join(names) if sys.argv[1:] == ["--list"] else __doc__.strip() + "\n\nNAME: " + ", ".join(names))
    sys.exit(0 if len(sys.argv) == 2 else 2)
if sys.argv[1] not in names:
    sys.exit(f"tool.py: no tool '{sys.argv[1]}' (known: {', '.join(names)})")
name = sys.argv.pop(1)
sys.argv[0] = f"tool.py {name}"
runpy.run_module(f"dropout_mpc.tools.{name}", run_name="__main__", alter_sys=True)
