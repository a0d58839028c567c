"""What people look at: the run report (report) and the rerun recording (recording)."""
