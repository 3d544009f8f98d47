# Every table of the paper at reduced counts (`make reproduce`; deployment paper-tables/quick):
# Table I's four scenes and Table II's three views as in the full protocol (they are cheap), Table
# III at 2 episodes per task (instances 0 and 1), no videos, and LoGNet on a one-object-per-family
# dataset for three epochs. Tables in reports/paper_quick/. Budget: 30 minutes on 2 cores from a
# warm venv; a second run recomputes nothing.
kind: paper
name: paper_quick
table1: table1.yaml
table2: table2.yaml
table3:
  file: table3.yaml
  overrides:
    - name=paper_quick_table3
    - tasks.0.episodes=2
    - tasks.1.episodes=2
    - tasks.2.episodes=2
    - tasks.3.episodes=2
    - tasks.4.episodes=2
    - videos=0
    - runner.kind=processes
    - runner.workers=2
lognet: ../training/quick.yaml
