"""scripts/real_robot.sh's scenario configs for a robot: the Warthog's two scenarios with this
robot's model, fitted plant, name and footprint.

    tool.py robot_configs OUT ROBOT
"""
import json
import sys


def main():
    out, robot = sys.argv[1], sys.argv[2]
    plant = json.load(open(f"{out}/plant.json"))["plant"]
    for sc in ("parking", "point_goal"):
        c = json.load(open(f"configs/warthog_{sc}.json"))
        c["model"]["weights"] = f"{out}/mlp.json"
        c["scenario"]["name"] = f"{robot}_{sc}"
        c["plant"].update(plant)
        # The robot's own name and footprint (half the diagonal of DRIVE's robot_param.yaml sizes:
        # Warthog 2.13 m x 1.52 m, Husky 0.84 m x 0.66 m).
        c["plant"]["robot"] = robot
        c["plant"]["radius"] = {"warthog": 1.308, "husky": 0.534}[robot]
        json.dump(c, open(f"{out}/{sc}.json", "w"), indent=2)


if __name__ == "__main__":
    main()
