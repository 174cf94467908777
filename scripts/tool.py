"""Runs one tool, with the built package (build/python, or $DMPC_PYTHON) first on sys.path:
- the package's generic tools (python/dropout_mpc/tools/NAME.py: the plots, the results table,
  the tree comparison, the PyTorch interop), installed with it;
- the study scripts' report writers and helpers (scripts/reports/NAME.py), which belong to the
  scripts beside them and are not installed.

    /usr/bin/python3 scripts/tool.py NAME ARGS...      e.g. tool.py plot_run results/parking
    /usr/bin/python3 scripts/tool.py --list

A package tool is the same as PYTHONPATH=build/python /usr/bin/python3 -m dropout_mpc.tools.NAME ARGS...
"""
import os
import runpy
import sys

here = os.path.dirname(os.path.abspath(__file__))
path = os.environ.get("DMPC_PYTHON") or os.path.join(here, "..", "build", "python")
sys.path.insert(0, os.path.abspath(path))
try:
    import dropout_mpc.tools as tools
except ImportError as e:
    sys.exit(f"tool.py: the Python package dropout_mpc is not built ({e}): run scripts/build.sh")
REPORTS = os.path.join(here, "reports")


def modules(d):
    return {f[:-3] for f in os.listdir(d) if f.endswith(".py") and f[0] != "_"}


package, reports = modules(os.path.dirname(tools.__file__)), modules(REPORTS)
names = sorted(package | reports)
if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help", "--list"):
    print("\n".join(names) if sys.argv[1:] == ["--list"] else __doc__.strip() + "\n\nNAME: " + ", ".join(names))
    sys.exit(0 if len(sys.argv) == 2 else 2)
if sys.argv[1] not in names:
    sys.exit(f"tool.py: no tool '{sys.argv[1]}' (known: {', '.join(names)})")
name = sys.argv.pop(1)
sys.argv[0] = f"tool.py {name}"
if name in package:
    runpy.run_module(f"dropout_mpc.tools.{name}", run_name="__main__", alter_sys=True)
else:
    runpy.run_path(os.path.join(REPORTS, name + ".py"), run_name="__main__")
