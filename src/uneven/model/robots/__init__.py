"""Built-in robot files (TOML link tables)."""
