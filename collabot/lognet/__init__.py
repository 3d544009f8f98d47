"""LoGNet, the paper's local grasp network: its config, network, loss and checkpoints, training,
evaluation and the episode's candidates from it (torch is imported by the modules that need it,
never by this package)."""
