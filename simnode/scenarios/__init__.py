"""Shipped scenario presets (TOML); `reentry scenarios` lists them."""
