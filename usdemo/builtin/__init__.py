"""Built-in plugins: ordinary hookimpl modules, registered before any entry point."""
