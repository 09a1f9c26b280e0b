"""scenekit: from a static scene of posed objects to an operable, simulator-ready one."""

from .pipeline import BuildOptions, BuildReport, ObjectReport, build_scene

__all__ = ["BuildOptions", "BuildReport", "ObjectReport", "build_scene"]
