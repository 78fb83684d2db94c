"""Global planning (SDBO and the PSO/DBO/IDBO baselines), path fitness, IDWA local replanning, the SDBO-IDWA executor and benchmark runners; nodes global_planner and local_planner."""
