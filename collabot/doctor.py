"""``collabot doctor``: what this machine can run (rendering, packages, providers)."""

from __future__ import annotations

import importlib.metadata
import os
import platform

PACKAGES = ("torch", "mujoco", "robosuite", "prefect", "open3d", "trimesh", "pycolmap", "ompl", "toppra",
            "ruckig", "cvxpy", "pandas", "numpy", "pydantic")
# Providers are configured through environment variables only; values are never printed.
PROVIDER_KEYS = {"openai": "OPENAI_API_KEY", "gemini": "GEMINI_API_KEY", "anthropic": "ANTHROPIC_API_KEY"}


def rendering_backend() -> str:
    """Try a tiny offscreen MuJoCo render and say which GL backend did it (or why it failed)."""
    import mujoco


    backend = os.environ.get("MUJOCO_GL", "")
    try:
        xml = "<mujoco><worldbody><geom size='1 1 0.1' type='plane'/></worldbody></mujoco>"
        model = mujoco.MjModel.from_xml_string(xml)
        with mujoco.Renderer(model, 32, 32) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as error:  # any GL failure is reported, not raised: doctor only diagnoses
        return f"{backend}: not working ({error.__class__.__name__}: {error})"
    return f"{backend}: working"


def report() -> str:
    """Human-readable diagnosis."""
    lines = [f"python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cores"]
    lines.append(f"rendering: {rendering_backend()}")
    lines.append("packages:")
    for name in PACKAGES:
        try:
            lines.append(f"  {name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            lines.append(f"  {name} missing")
    lines.append("providers:")
    lines.append("  geometric, random: available (no model needed)")
    for provider, variable in PROVIDER_KEYS.items():
        state = "configured" if os.environ.get(variable) else f"not configured (set {variable})"
        lines.append(f"  {provider}: {state}")
    return "\n".join(lines)
