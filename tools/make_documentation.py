"""Fill an FMU's documentation template with the variable table written by its `describe`,
and say which platforms the archive carries and how each binary is tested.

usage: make_documentation.py TEMPLATE DESCRIBE_BINARY OUTPUT [BINARIES_FOLDER]
The template holds the prose (what the model is, its limits); `<!-- VARIABLES -->` marks
where the table goes, so the documented interface is the compiled one. With the staged
archive's binaries/ folder, a "Platforms" section (one row per binary folder) goes before the
"Variables" heading (or the end of the body).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

LINUX = (
    "gcc (Debian 12), glibc",
    "tested: the project's test suite (fmpy, Ecos, the raw C drivers, valgrind)",
)
WINDOWS = (
    "mingw-w64 gcc (Debian 12), runtime linked statically; imports only KERNEL32 and msvcrt",
    "tested under Wine (64-bit): the default experiment and a bad parameter, against the "
    "Linux binary (to 1e-12 of each output's peak; OrbitalStabilizer's orbit, Riccati "
    "solution and Floquet multipliers to 1e-6, as mingw-w64's libm rounds atan2 and pow "
    "differently from glibc's in the last bit, which moves adaptive step points)",
)
MACOS_NOTE = "built, not run: its numbers are not checked (macOS's libm is not glibc's)"
PLATFORMS = {
    "linux64": ("Linux x86_64", *LINUX),
    "x86_64-linux": ("Linux x86_64", *LINUX),
    "win64": ("Windows x86_64", *WINDOWS),
    "x86_64-windows": ("Windows x86_64", *WINDOWS),
    "darwin64": (
        "macOS 11+, Intel and Apple silicon (one universal file)",
        "zig cc (clang)",
        MACOS_NOTE,
    ),
    "x86_64-darwin": ("macOS 11+, Intel", "zig cc (clang)", MACOS_NOTE),
    "aarch64-darwin": ("macOS 11+, Apple silicon", "zig cc (clang), ad-hoc signed", MACOS_NOTE),
}


def platforms_section(binaries: Path) -> str:
    rows = []
    for folder in sorted(p for p in binaries.iterdir() if p.is_dir()):
        if folder.name not in PLATFORMS:
            sys.exit(f"{folder}: no description of platform {folder.name} in {__file__}")
        platform, built, tested = PLATFORMS[folder.name]
        files = ", ".join(sorted(p.name for p in folder.iterdir()))
        rows.append(
            f"<tr><td>binaries/{folder.name}/{files}</td><td>{platform}</td>"
            f"<td>{built}</td><td>{tested}</td></tr>"
        )
    return (
        "<h2>Platforms</h2>\n<table>\n<tr><th>binary</th><th>platform</th><th>built with</th>"
        "<th>tested</th></tr>\n" + "\n".join(rows) + "\n</table>\n"
    )


def main() -> None:
    if len(sys.argv) not in (4, 5):
        sys.exit(__doc__)
    template, describe, output = sys.argv[1:4]
    table = subprocess.run([describe, "html"], check=True, capture_output=True, text=True).stdout
    text = Path(template).read_text()
    if "<!-- VARIABLES -->" not in text:
        sys.exit(f"{template}: no <!-- VARIABLES --> marker")
    text = text.replace("<!-- VARIABLES -->", table)
    if len(sys.argv) == 5:
        section = platforms_section(Path(sys.argv[4]))
        anchor = "<h2>Variables</h2>" if "<h2>Variables</h2>" in text else "</body>"
        text = text.replace(anchor, section + anchor, 1)
    Path(output).write_text(text)


if __name__ == "__main__":
    main()
