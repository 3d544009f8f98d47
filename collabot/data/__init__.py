"""Datasets: grasp annotation, DA²-layout files, local samples (Eq. 3), shards and the torch Dataset."""
