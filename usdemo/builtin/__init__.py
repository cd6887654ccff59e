"""Built-in reader and writer plugins: ordinary hookimpl modules, registered before any entry point.

The built-in estimators are plugins the same way, each in its own package (:mod:`usdemo.estimators`).
"""
