"""MJCF assets (data only): hands, shared scene parts, one scene per task."""
