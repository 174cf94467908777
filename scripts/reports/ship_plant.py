"""SHIP=1 scripts/real_robot.sh warthog: the fitted plant into configs/warthog_{parking,point_goal}.json.

    tool.py ship_plant OUT
"""
import json
import sys


def main():
    plant = json.load(open(f"{sys.argv[1]}/plant.json"))["plant"]
    for sc in ("parking", "point_goal"):
        path = f"configs/warthog_{sc}.json"
        c = json.load(open(path))
        c["plant"].update(plant)
        open(path, "w").write(json.dumps(c, indent=2) + "\n")


if __name__ == "__main__":
    main()
