"""What a run folder and its bag say: metrics, plots, ground_truth.csv."""
