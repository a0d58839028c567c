"""The planners: the paper's selection (selection), sgpg-share's facades and stereo partners (facades, partners), sgpg-global's reverse pass (reverse_pass) and the grid baselines (grids)."""
