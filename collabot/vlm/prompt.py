"""Grasp-selection prompts from text files, with the paper's three modules switchable for the ablation.

Modules (paper, "Grasp Points Selection"; Table II): A the evaluation metrics, B chain of thought
(locate every label first, then reason), C an output example. The task statement and the answer
format are always present, so every variant can be parsed by the same parser.
"""

from __future__ import annotations

from importlib import resources

MODULE_FILES = {"A": "module_a_metrics.txt", "B": "module_b_reasoning.txt", "C": "module_c_examples.txt"}
VARIANTS = {"full": "ABC", "w/o C": "AB", "w/o B": "AC", "w/o BC": "A", "w/o ABC": ""}
"""Table II's prompt variants → the modules each contains."""


def _template(name: str) -> str:
    return resources.files("collabot.vlm").joinpath("prompts", "grasp_selection", name).read_text()


def grasp_selection_prompt(variant: str, instruction: str, object_name: str, num_robots: int,
                           num_candidates: int) -> str:
    """The prompt text of one ablation ``variant`` (a key of ``VARIANTS``)."""
    if variant not in VARIANTS:
        raise KeyError(f"prompt variant {variant!r} not found; available: {', '.join(VARIANTS)}")
    values = {"instruction": instruction, "object_name": object_name, "num_robots": num_robots,
              "num_candidates": num_candidates, "example_labels": ", ".join(str(i + 1) for i in range(num_robots))}
    parts = ["task.txt", *(MODULE_FILES[module] for module in VARIANTS[variant]), "answer_format.txt"]
    return "\n\n".join(_template(part).strip().format(**values) for part in parts) + "\n"
