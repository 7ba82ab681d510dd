"""Studies over runs: the paper's conditions, compare, the Section V reproduction, a run's report,
campaigns and their reports."""
