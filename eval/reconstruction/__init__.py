"""Reconstruction on the CPU: SfM with pycolmap (sfm, pairs), dense stereo and fusion (dense, dense_refs, voxels)."""
