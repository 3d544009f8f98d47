# Component ablation (reports/ablation/, or the `ablation` section of a paper config): Table III's
# experiment on the first 4 episodes of each task (the same seeds, instances and placements as
# Table III's first 4, so the base row is a cache hit after Table III), with one component
# replaced per variant: the grasps' balance refinement, stage-2 replanning, the IK follower (the
# closed-chain NEO controller instead), the geometric selector (a random one instead). Every variant
# runs the base's 20 episodes; the report pairs them with the base's (exact McNemar) and gives each
# rate its 95 % Wilson interval. About 40 minutes on 2 cores beyond Table III.
kind: ablation
name: ablation
base_name: CollaBot (ours)
experiment: table3.yaml
experiment_overrides:
  - name=ablation
  - videos=0
  - tasks.0.episodes=4
  - tasks.1.episodes=4
  - tasks.2.episodes=4
  - tasks.3.episodes=4
  - tasks.4.episodes=4
  - runner.kind=processes
  - runner.workers=2
variants:
  - {name: no grasp refinement, overrides: [stages.refinement.enabled=false]}
  - {name: no stage-2 replanning, overrides: [stages.planning.stage2_replans=0]}
  - {name: NEO follower instead of IK, overrides: [stages.planning.follower=neo]}
  - {name: random selector, overrides: [stages.selection.selector=random]}
  - {name: LoGNet candidates, overrides: [stages.grasping.source=lognet]}
# more components are one line each, e.g. {name: straight object path, overrides:
# [stages.planning.object_path=straight]} or {name: min-jerk timing, overrides: [stages.planning.timing=min_jerk]}
