"""Parallel-jaw grasps: the gripper model, grasp records, samplers, collision checks."""
