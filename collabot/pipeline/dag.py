"""The pipeline's DAG drawn from the stage table (Mermaid text), so the picture cannot drift from the code."""

from __future__ import annotations

from collections.abc import Sequence

from collabot.pipeline.table import STAGE, STAGES, Stage


def mermaid(stages: Sequence[Stage] = STAGES) -> str:
    """A Mermaid flowchart: one node per stage (its version; the files it writes), an edge per
    artifact input, and the run parameters each stage reads as dotted inputs."""
    lines = ["flowchart TD"]
    parameters: set[str] = set()
    for stage in stages:
        files = f"<br/>writes {stage.images}/*.png" if stage.images else ""
        lines.append(f'    {stage.name}["{stage.name} v{stage.version}{files}"]')
    for stage in stages:
        for source in dict.fromkeys(stage.inputs.values()):
            if source in STAGE:
                lines.append(f"    {source} --> {stage.name}")
            else:
                node = "p_" + source.replace(".", "_")
                if node not in parameters:
                    parameters.add(node)
                    lines.append(f"    {node}([{source}])")
                lines.append(f"    {node} -.-> {stage.name}")
    return "\n".join(lines)
