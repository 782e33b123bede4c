"""The teacher's grading engine: intake -> extract -> sandbox -> check -> report."""
