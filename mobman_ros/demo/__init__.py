"""The demo behind `make demo`: planner, fake robot and recorder on the paper's scenario."""
