"""RNR-Nav (Section IV-C): simulated robot, occupancy map, safe planner, local goals, image-goal navigation."""
