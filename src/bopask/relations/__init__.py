"""Relations between the objects of a view: spatial (left/right, front/behind, above/below), depth order,
instance qualifiers (leftmost, nearest, ...) and rearrangement blockers."""
