"""The package's generic tools, one module each, run as `scripts/tool.py NAME ARGS...` (or
`python3 -m dropout_mpc.tools.NAME ARGS...`): the plots of a run, a sweep, a calibration and a
replay, the results table, the comparison of two output trees, and the PyTorch interop. They read
run and sweep directories through dropout_mpc.rundir. The studies' report writers are not here:
they live beside their scripts, in scripts/reports/."""
