# The paper's full protocol (deployment paper-tables/full): Table I (4 scenes), Table II (3 views),
# Table III (5 tasks x 10 episodes, a video of each task's first episode) and the LoGNet comparison.
# Tables in reports/paper/. LoGNet trains on the small dataset (configs/training/small.yaml, about
# 15 minutes on 2 CPU cores): the paper-size training (configs/training/paper.yaml, 89k samples,
# 60 epochs) wants a GPU, `--set` cannot swap a section's file, so edit `lognet:` to run it.
# Add VLM provider files to table1.yaml / table2.yaml (and `table3.stages.selection.provider`)
# for the VLM columns; without one every selection is model-free and the tables say so.
kind: paper
name: paper
table1: table1.yaml
table2: table2.yaml
table3:
  file: table3.yaml
  overrides:
    - name=paper_table3
    - runner.kind=processes
    - runner.workers=2
lognet: ../training/small.yaml
# the Diffusion Policy baseline on table3's episodes (its own report in reports/paper/dp_baseline/)
dp_baseline: ../baselines/dp_cpu.yaml
# component ablations on Table III's first 4 episodes per task, paired with ours (reports/paper/ablation/)
ablation: ablation.yaml
