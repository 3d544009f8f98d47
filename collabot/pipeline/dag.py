"""The pipeline's DAG drawn from the stage table (Mermaid text), so the picture cannot drift from the code."""

from __future__ import annotations

from collections.abc import Sequence

from collabot.pipeline.table import STAGE, STAGES, Stage


def mermaid(stages: Sequence[Stage] = STAGES) -> str:
    """A Mermaid flowchart: one node per stage (its version, the run parameters it reads and the
    files it writes) and one edge per artifact it reads."""
    lines = ["flowchart TD"]
    for stage in stages:
        reads = [source for source in dict.fromkeys(stage.inputs.values()) if source not in STAGE]
        label = [f"{stage.name} v{stage.version}"]
        label += [f"reads {', '.join(reads)}"] if reads else []
        label += [f"writes {stage.images}/*.png"] if stage.images else []
        lines.append(f'    {stage.name}["{"<br/>".join(label)}"]')
    for stage in stages:
        lines += [f"    {source} --> {stage.name}" for source in dict.fromkeys(stage.inputs.values())
                  if source in STAGE]
    return "\n".join(lines)
