"""Faster inference paths for trained models (opt-in through the `inference` params; the default is float32)."""
