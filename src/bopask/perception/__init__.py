"""Perception: clouds from depth and masks, normals, voxels, outliers, fusion, and segmentation sources."""
