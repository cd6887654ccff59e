"""Estimators that live in packages of their own: each a plugin module plus its algorithm modules."""
