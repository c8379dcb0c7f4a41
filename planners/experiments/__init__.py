"""The paper's planner experiments (``dsbp experiments <study>``): CSV, markdown and PNG."""
