"""The rows of a dataset CSV whose session is below LAST (scripts/warthog_sessions.sh's inner set).

    tool.py sessions_before DATASET OUT LAST
"""
import csv
import sys


def main():
    rows = list(csv.DictReader(open(sys.argv[1])))
    w = csv.DictWriter(open(sys.argv[2], "w", newline=""), fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(r for r in rows if int(r["session"]) < int(sys.argv[3]))


if __name__ == "__main__":
    main()
