"""Pick-and-place paths: collision world, RRT (ours and OMPL's), RDP simplification, projection.

Entry point: `bopask.plan.api.plan_path(layout, from_index, to_index, cfg, seed)`.
"""
