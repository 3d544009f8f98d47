"""Learned baselines that CollaBot is compared against (Diffusion Policy over all robots' actions)."""
