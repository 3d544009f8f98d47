# Table II: the prompt ablation on one TABLE-2 table seen from three robot placements (PROTOCOL.md).
# Add provider files under `providers` (e.g. ../vlm/gemini25pro.yaml with $GEMINI_API_KEY set);
# without one the model-free selectors run and the table says that no VLM was used.
kind: prompt_ablation
name: table2
views:
  - {label: view 1, task: ../tasks/table2_views.yaml, seed: 11}
  - {label: view 2, task: ../tasks/table2_views.yaml, seed: 12}
  - {label: view 3, task: ../tasks/table2_views.yaml, seed: 13}
variants: ["w/o ABC", "w/o BC", "w/o B", "w/o C", "full"]
providers: []
stages:
  perception: {source: cameras, segmenter: geometric, image_width: 320, image_height: 240}
  grasping: {source: analytic, friction: 0.5}
  selection: {friction: 0.5}
report_dir: reports/table2
