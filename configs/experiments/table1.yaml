# Table I: grasp selection on the paper's four scenes (PROTOCOL.md), each a fixed instance and
# robot placement (its seed). Model-free selectors always run; add VLM provider files under
# `providers` (e.g. ../vlm/gpt41.yaml with $OPENAI_API_KEY set) for the VLM columns.
kind: grasp_selection
name: table1
scenes:
  - {label: TABLE-2, task: ../tasks/table2.yaml, seed: 3}
  - {label: TABLE-3, task: ../tasks/table3.yaml, seed: 3}
  - {label: Tilted TABLE, task: ../tasks/tilted_table.yaml, seed: 3}
  - {label: CHAIR, task: ../tasks/chair.yaml, seed: 3}
selectors: [geometric, optimal, random]
providers: []
prompt_variant: full
# K candidates per scene from each source checked on the true mesh (candidates.md); lognet is the
# packaged checkpoint, so `make reproduce` runs it without training
candidate_sources: [analytic, lognet]
stages:
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {source: analytic, friction: 0.5}
  selection: {friction: 0.5}
report_dir: reports/table1
