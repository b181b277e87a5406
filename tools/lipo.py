"""Join thin 64-bit Mach-O files into one universal ("fat") file, as Apple's lipo -create does.

usage: lipo.py OUTPUT INPUT...

For FMI 2's binaries/darwin64, which has to serve Intel and Apple-silicon Macs from one file.
Layout (mach-o/fat.h): a big-endian fat_header (magic 0xcafebabe, number of slices), one
fat_arch per slice (cputype, cpusubtype, offset, size, log2 alignment), then each slice
unchanged at a 16 KiB boundary (arm64's page size; x86_64 needs 4 KiB). Each slice keeps
its own code signature, which covers the slice alone.
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

FAT_MAGIC = 0xCAFEBABE
MH_MAGIC_64 = 0xFEEDFACF
ALIGN = 14


def universal(slices: list[bytes]) -> bytes:
    header = struct.pack(">II", FAT_MAGIC, len(slices))
    offset = 1 << ALIGN
    arches, body = [], b""
    for image in slices:
        magic, cputype, cpusubtype = struct.unpack_from("<Iii", image)
        if magic != MH_MAGIC_64:
            raise SystemExit(f"not a thin 64-bit Mach-O file (magic {magic:#x})")
        arches.append(struct.pack(">iiIII", cputype, cpusubtype, offset, len(image), ALIGN))
        padding = offset - (len(header) + 20 * len(slices) + len(body))
        body += b"\0" * padding + image
        offset += -(-len(image) // (1 << ALIGN)) * (1 << ALIGN)
    return header + b"".join(arches) + body


def main() -> None:
    if len(sys.argv) < 3:
        raise SystemExit("usage: lipo.py OUTPUT INPUT...")
    output, *inputs = sys.argv[1:]
    Path(output).write_bytes(universal([Path(p).read_bytes() for p in inputs]))


if __name__ == "__main__":
    main()
