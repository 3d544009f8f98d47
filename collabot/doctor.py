"""``collabot doctor``: what this machine can run (rendering, packages, providers)."""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import platform

from collabot.vlm.providers.config import DEFAULT_KEY_ENV

PACKAGES = ("torch", "mujoco", "robosuite", "prefect", "open3d", "trimesh", "pycolmap", "ompl", "toppra",
            "ruckig", "cvxpy", "pandas", "numpy", "pydantic")
# Each provider kind's SDK: (module imported, distribution whose version is shown).
PROVIDER_SDKS = {"openai": ("openai", "openai"), "gemini": ("google.genai", "google-genai"),
                 "anthropic": ("anthropic", "anthropic")}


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
    lines.append("  geometric, random, optimal: available (no model needed)")
    lines += [f"  {kind}: {provider_status(kind)}" for kind in PROVIDER_SDKS]
    lines.append("  replay: usable (no key needed; answers from a recorded cache_dir)")
    return "\n".join(lines)


def sdk_status(kind: str) -> tuple[bool, str]:
    """Whether the SDK of provider ``kind`` imports, and a phrase saying which version or why not."""
    module, distribution = PROVIDER_SDKS[kind]
    try:
        importlib.import_module(module)
    except Exception as error:  # a broken install is reported, not raised: doctor only diagnoses
        return False, f"sdk {distribution} does not import ({error.__class__.__name__}: {error})"
    return True, f"sdk {distribution} {importlib.metadata.version(distribution)}"


def provider_status(kind: str) -> str:
    """One line: is the default key variable set (its value is never shown), does the SDK import, so usable?"""
    variable = DEFAULT_KEY_ENV[kind]
    has_key = bool(os.environ.get(variable))
    imports, sdk = sdk_status(kind)
    key = f"configured ({variable} set)" if has_key else f"not configured (set {variable})"
    verdict = "usable" if has_key and imports else "not usable"
    return f"{key}, {sdk}: {verdict}"
