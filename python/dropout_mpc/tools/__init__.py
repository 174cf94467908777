"""The reports' writers and the plots, one module each, run as
`scripts/tool.py NAME ARGS...` (or `python3 -m dropout_mpc.tools.NAME ARGS...`). They read
run and sweep directories through dropout_mpc.rundir and compute every interval with
dropout_mpc.stats; the study scripts in scripts/ run the CLI and then one of these."""
