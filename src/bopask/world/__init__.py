"""World frame: the support plane → T_world_from_cam (from depth or from posed models), and static layouts."""
