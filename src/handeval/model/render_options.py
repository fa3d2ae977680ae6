"""The poses and backends of :func:`handeval.model.render.render_design`, apart so the CLI checks them quickly."""

from __future__ import annotations

POSES: tuple[str, ...] = ("rest", "closed")
BACKENDS: tuple[str, ...] = ("auto", "mujoco", "matplotlib")
GL_BACKENDS: tuple[str, ...] = ("egl", "osmesa")
