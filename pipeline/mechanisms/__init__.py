"""Mechanisms from a description file (docs/mechanisms.md): `description.py` loads and
validates one (the data in `model.py`, the fields read by `fields.py`, the checks at the
defaults in `checks.py`), `codegen.py` writes the generic kernel's C tables;
`python -m pipeline.mechanisms <file.toml> <outdir>`."""
