"""The bump-versus-displacement feature on the Blender side: per-object settings (the one source
of truth), the bump material, the displaced twin, and keeping both in step with the settings."""
