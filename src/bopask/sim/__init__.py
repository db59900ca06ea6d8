"""Execution in physics (MuJoCo): grasp trials, pick-and-place, and model answers lifted to 3D.

A Layout becomes a MuJoCo scene (`scene.py`: the table, each object as convex pieces with mass and
friction, a floating Franka-hand gripper driven as a mocap body with two force-limited fingers);
`trial.py` runs one grasp, `place.py` carries an object along a path, `lift.py` turns a model's 2D
answers into 3D grasps and paths, `evaluate.py` runs whole datasets.
"""
