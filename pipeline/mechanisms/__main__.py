"""python -m pipeline.mechanisms <file.toml> <outdir>: validate a mechanism description and
write the generic kernel's tables (linkage_vars.h, tables.c) into outdir. Exit status 2 and
one line naming the file, the field and what is allowed on a bad description."""

from __future__ import annotations

import sys

from .codegen import write_tables
from .description import DescriptionError, load_description


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m pipeline.mechanisms <file.toml> <outdir>", file=sys.stderr)
        return 2
    try:
        desc = load_description(argv[0])
    except DescriptionError as exc:
        print(f"bad mechanism description: {exc}", file=sys.stderr)
        return 2
    for path in write_tables(desc, argv[1]):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
