# The compliant closed chain on and off (reports/closed_chain/): Table III's 50 episodes with the
# default rigid position tracking as the base row, paired with the same episodes where every arm
# gives way to its part of the interaction wrench read at its wrist (collabot/sim/compliance.py).
# Perception, grasps and plans are shared (the compliance is the rollout's own part of the cache
# key), so the variant reruns only the 50 rollouts.
kind: ablation
name: closed_chain
base_name: rigid tracking (default)
experiment: table3.yaml
experiment_overrides:
  - name=closed_chain
  - videos=0
  - runner.kind=processes
  - runner.workers=2
variants:
  - {name: compliant closed chain, overrides: [stages.compliance.enabled=true]}
