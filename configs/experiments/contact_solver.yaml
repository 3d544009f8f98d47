# MuJoCo's no-slip solver on and off (reports/contact_solver/): Table III's 50 episodes with the
# default contact model (no-slip off) as the base row, paired with the same episodes with 10
# no-slip passes (the default until this comparison). Measured at the change: 44/50 off against
# 34/50 on (exact McNemar p = 0.013; closed-chain failures 6 -> 0), the rollout 1.43x faster, with
# a script calling the pipeline per episode; not yet run through this config. The base row is
# Table III's cache; the variant's 50 episodes took 21 min in one process while the base's ran beside it.
kind: ablation
name: contact_solver
base_name: no-slip off (default)
experiment: table3.yaml
experiment_overrides:
  - name=contact_solver
  - videos=0
  - runner.kind=processes
  - runner.workers=2
variants:
  - {name: no-slip solver (10 passes), overrides: [stages.sim.noslip_iterations=10]}
