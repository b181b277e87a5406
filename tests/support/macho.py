"""Just enough of a Mach-O reader to check the FMUs' macOS binaries on Linux (no Apple tools):
the slices of a universal file, and per slice the CPU, the file type, the linked dylibs, the
install name, the minimum macOS, whether it is code-signed, and the exported symbols.
Layout: mach-o/loader.h, mach-o/nlist.h and mach-o/fat.h of Apple's SDK."""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

FAT_MAGIC = 0xCAFEBABE
MH_MAGIC_64 = 0xFEEDFACF
MH_DYLIB = 6
CPU_X86_64 = 0x01000007
CPU_ARM64 = 0x0100000C
LC_SYMTAB, LC_LOAD_DYLIB, LC_ID_DYLIB = 0x2, 0xC, 0xD
LC_CODE_SIGNATURE, LC_BUILD_VERSION = 0x1D, 0x32
N_STAB, N_TYPE, N_EXT, N_SECT = 0xE0, 0x0E, 0x01, 0x0E


@dataclass
class Slice:
    cpu: int
    filetype: int
    dylibs: list[str] = field(default_factory=list)
    install_name: str = ""
    min_macos: tuple[int, int] = (0, 0)
    signed: bool = False
    exports: set[str] = field(default_factory=set)


def slices(data: bytes) -> list[bytes]:
    """The thin images of a universal file, or the file itself."""
    if struct.unpack_from(">I", data)[0] != FAT_MAGIC:
        return [data]
    count = struct.unpack_from(">I", data, 4)[0]
    out = []
    for i in range(count):
        _, _, offset, size, _ = struct.unpack_from(">iiIII", data, 8 + 20 * i)
        out.append(data[offset : offset + size])
    return out


def _string(data: bytes, offset: int) -> str:
    return data[offset : data.index(b"\0", offset)].decode()


def read(image: bytes) -> Slice:
    magic, cpu, _, filetype, ncmds = struct.unpack_from("<IiiII", image)
    assert magic == MH_MAGIC_64, f"not a 64-bit Mach-O image (magic {magic:#x})"
    info = Slice(cpu=cpu, filetype=filetype)
    offset = 32  # sizeof(struct mach_header_64)
    for _ in range(ncmds):
        cmd, size = struct.unpack_from("<II", image, offset)
        if cmd in (LC_LOAD_DYLIB, LC_ID_DYLIB):
            name = _string(image, offset + struct.unpack_from("<I", image, offset + 8)[0])
            if cmd == LC_LOAD_DYLIB:
                info.dylibs.append(name)
            else:
                info.install_name = name
        elif cmd == LC_BUILD_VERSION:
            minos = struct.unpack_from("<I", image, offset + 12)[0]
            info.min_macos = (minos >> 16, (minos >> 8) & 0xFF)
        elif cmd == LC_CODE_SIGNATURE:
            info.signed = True
        elif cmd == LC_SYMTAB:
            symoff, nsyms, stroff, _ = struct.unpack_from("<IIII", image, offset + 8)
            for i in range(nsyms):
                strx, ntype = struct.unpack_from("<IB", image, symoff + 16 * i)
                defined_external = ntype & N_EXT and (ntype & N_TYPE) == N_SECT
                if defined_external and not ntype & N_STAB:
                    info.exports.add(_string(image, stroff + strx))
        offset += size
    return info
