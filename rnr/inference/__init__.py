"""Faster inference paths for trained models (opt-in; the stages run the float32 models)."""
