"""Fill an FMU's documentation template with the variable table written by its `describe`.

usage: make_documentation.py TEMPLATE DESCRIBE_BINARY OUTPUT
The template holds the prose (what the model is, its limits); `<!-- VARIABLES -->` marks
where the table goes, so the documented interface is the compiled one.
"""

import subprocess
import sys
from pathlib import Path


def main() -> None:
    template, describe, output = sys.argv[1:4]
    table = subprocess.run([describe, "html"], check=True, capture_output=True, text=True).stdout
    text = Path(template).read_text()
    if "<!-- VARIABLES -->" not in text:
        sys.exit(f"{template}: no <!-- VARIABLES --> marker")
    Path(output).write_text(text.replace("<!-- VARIABLES -->", table))


if __name__ == "__main__":
    main()
