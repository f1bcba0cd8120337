"""Render-engine settings that differ between Blender versions."""

import bpy


def eevee_id() -> str:
    """EEVEE's engine identifier: 'BLENDER_EEVEE_NEXT' in 4.2-4.5, 'BLENDER_EEVEE' from 5.0."""
    return "BLENDER_EEVEE_NEXT" if bpy.app.version < (5, 0, 0) else "BLENDER_EEVEE"


def use_cycles_cpu(scene, samples: int = 16, seed: int = 0) -> None:
    """Cycles on the CPU, deterministic (fixed seed, no denoiser, no adaptive sampling)."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.samples = samples
    cycles.preview_samples = samples
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.seed = seed
    scene.render.use_persistent_data = False


def use_eevee(scene, samples: int = 16) -> None:
    scene.render.engine = eevee_id()
    scene.eevee.taa_render_samples = samples


def use_standard_view(scene) -> None:
    """Standard view transform: a neutral mapping, so images compare like for like."""
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
