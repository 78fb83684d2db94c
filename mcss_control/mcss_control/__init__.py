"""Force-position coordination, supervisor and mission orchestration of the MCSS; nodes coordinator, supervisor, mission; the mcss command line; launch and config of the whole graph."""
