"""Mechanisms from a description file: validate it (description.py) and write the generic
kernel's C tables (codegen.py); `python -m pipeline.mechanisms <file.toml> <outdir>`."""
