"""One archive per FMU for Linux, Windows and macOS; the Windows binaries run, not only built.

`make fmus` puts a Linux shared object, a Windows DLL (Debian's mingw-w64, the same C flags
and SUNDIALS configuration) and macOS dylibs (zig cc) into every archive. Here:

* the archive holds exactly binaries/linux64 + win64 + darwin64 (FMI 2) or x86_64-linux +
  x86_64-windows + x86_64-darwin + aarch64-darwin (FMI 3), and fmpy sees every platform
  (`fmpy validate` runs on every archive in test_fmi3.py);
* each DLL imports only Windows system DLLs (no libgcc or winpthread beside it) and exports
  exactly the fmi2* / fmi3* functions (the mingw objdump);
* each macOS binary (read with tests/support/macho.py) is a dylib for the right CPUs (darwin64: one
  universal file with x86_64 and arm64), links only libSystem, exports the fmi2* / fmi3*
  functions and the two symbols the linker defines in every dylib, needs macOS 11, and is
  code-signed on arm64. The macOS binaries are built, not run;
* rebuilt into another folder, the Linux, Windows and macOS binaries are byte-identical;
* fmus/tests/fmi_run.c, cross-compiled for Windows, runs each FMU's Windows binary under Wine
  (one 64-bit prefix per test session, in a temporary folder): the default experiment, a bad
  parameter, the default experiment again after Reset. The same driver compiled for Linux runs
  the Linux binary, and reproduces fmpy's reference result of the archive bitwise.

Windows against Linux, max |difference| over the run, relative to the output's peak (plus
1e-14 absolute: outputs that are zero up to rounding, as OrbitalStabilizer's I and v on its
orbit, ~1e-17): 1e-12, the issue's bound, for every output except OrbitalStabilizer's orbit,
Riccati solution and Floquet multipliers, which come out of adaptive integrations whose step
points move with the last bit of libm's atan2 and pow (mingw-w64's rounds differently from
glibc's for ~0.1 % of arguments): 1e-6, the tolerance for integrated quantities
(docs/case_study.md sec. 7).
Measured (FMI 2 = FMI 3): Mechanism 1.4e-16 (4 of 10 010 values not bitwise), ZeroDynamics
8e-21 (2 of 1 818, a zero crossing of r_xdot; its right-hand side runs on Chebyshev tables,
no libm), OrbitalStabilizer u 4e-16, T_q 1.5e-12, P 8.1e-11, the Floquet multipliers 1.2e-9
(glibc's own path for CPUs without FMA moves them by 2.3e-9 on Linux).

Skipped with their reason: the Wine runs where Wine is not installed; the Windows (macOS)
checks when the FMUs were built without them (`make test WINDOWS=0` sets SYNERGY_WINDOWS=0,
MACOS=0 SYNERGY_MACOS=0).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import fmpy
import macho
import numpy as np
import pytest
from fmu_files import (
    BINARY_DIR,
    HEADERS,
    MODELS,
    VERSIONS,
    WINDOWS_BINARY_DIR,
    built,
    co_simulation_functions,
)

from pipeline.paths import FMU_DIR

ROOT = Path(__file__).resolve().parents[2]
WINDOWS_BUILT = os.environ.get("SYNERGY_WINDOWS", "1") not in ("0", "no", "false")
MACOS_BUILT = os.environ.get("SYNERGY_MACOS", "1") not in ("0", "no", "false")
windows_only = pytest.mark.skipif(
    not WINDOWS_BUILT, reason="the FMUs were built without Windows binaries (WINDOWS=0)"
)
macos_only = pytest.mark.skipif(
    not MACOS_BUILT, reason="the FMUs were built without macOS binaries (MACOS=0)"
)
MACOS_DIRS = {
    2: {"darwin64": ("x86_64", "arm64")},
    3: {"x86_64-darwin": ("x86_64",), "aarch64-darwin": ("arm64",)},
}
CPU = {"x86_64": macho.CPU_X86_64, "arm64": macho.CPU_ARM64}
# defined by the linker in every dylib (the Mach-O header, the C++ ABI's DSO handle)
LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}
DRIVER = FMU_DIR / "bin" / "fmi_run"
WINDOWS_DRIVER = FMU_DIR / "bin" / "fmi_run.exe"
OBJDUMP = "x86_64-w64-mingw32-objdump"
BAD = ("k_b", -0.1, "k_b = -0.1 is outside the allowed range [0, 1000] N.m/rad")
# what a Windows DLL may import: the system DLLs present on every Windows
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "user32.dll", "advapi32.dll"}

PLATFORM_RTOL = 1e-12  # the bound
INTEGRATED_RTOL = 1e-6  # docs/case_study.md sec. 7: integrated quantities
NOISE_FLOOR = 1e-14  # absolute: outputs that are zero up to rounding
INTEGRATED = {
    "OrbitalStabilizer": {"T_q", "t_turn", "x_turn", "Delta_1", "Delta_2", "P_min_eig"}
    | {"riccati_residual", "floquet_max_abs"}
    | {f"P{s}_{ij}" for s in ("", "0") for ij in ("11", "12", "13", "22", "23", "33")}
    | {f"floquet_{k}_{part}" for k in (1, 2, 3) for part in ("re", "im")},
}
# a residual is measured against what it is the residual of: |P(T) - P(0)| against P
SCALE_OF = {"riccati_residual": "P0_22"}


def tolerance(name: str, output: str) -> float:
    return INTEGRATED_RTOL if output in INTEGRATED.get(name, set()) else PLATFORM_RTOL


def run(command: list[str], env: dict[str, str] | None = None) -> dict:
    """Run the driver (Linux, or Windows under Wine) and parse its JSON."""
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, f"{command} failed ({done.returncode}): {done.stderr[-2000:]}"
    return json.loads(done.stdout)


@dataclass
class Wine:
    exe: str
    env: dict[str, str]

    def run(self, program: Path, *args: str) -> dict:
        return run([self.exe, str(program), *args], self.env)


def find_wine() -> str | None:
    for name in ("wine64", "wine"):
        if path := shutil.which(name):
            return path
    debian = Path("/usr/lib/wine/wine64")  # Debian's wine64 without the `wine` wrapper package
    return str(debian) if debian.is_file() else None


@pytest.fixture(scope="session")
def wine(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Wine]:
    """Wine with a fresh 64-bit prefix for this session (created once: ~7 s), stopped after."""
    if not WINDOWS_BUILT:
        pytest.skip("the FMUs were built without Windows binaries (WINDOWS=0)")
    exe = find_wine()
    if exe is None:
        pytest.skip(
            "Wine is not installed, so the Windows binaries are built and inspected but not run "
            "(Debian: apt-get install --no-install-recommends wine64, as make setup does)"
        )
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = dict(
        os.environ,
        WINEPREFIX=str(prefix),
        WINEARCH="win64",
        WINEDEBUG="-all",
        WINEDLLOVERRIDES="mscoree,mshtml=",  # no Mono or Gecko installer prompts
    )
    # one persistent wineserver for the session, detached from our pipes (a server started by
    # a captured run would hold its pipes open, and the run would wait for the server to quit)
    server = shutil.which("wineserver") or str(Path(exe).with_name("wineserver"))
    quiet = dict(stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subprocess.run([server, "-p"], env=env, timeout=60, check=True, **quiet)
    try:
        boot = subprocess.run([exe, "wineboot", "--init"], env=env, timeout=300, **quiet)
        assert boot.returncode == 0, f"wineboot --init failed ({boot.returncode})"
        yield Wine(exe, env)
    finally:
        # stop this prefix's wineserver (keyed by WINEPREFIX: no other Wine is touched)
        subprocess.run([server, "-k"], env=env, timeout=60, **quiet)


@pytest.fixture(scope="session")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Path]:
    out = {}
    for name in MODELS:
        for version in VERSIONS:
            folder = tmp_path_factory.mktemp(f"{name}{version}")
            zipfile.ZipFile(built(name, version)).extractall(folder)
            out[name, version] = folder
    return out


@pytest.fixture(scope="session")
def linux_runs(unzipped) -> dict[tuple[str, int], dict]:
    assert DRIVER.is_file(), f"{DRIVER} is missing: build with `make fmus`"
    bad = f"{BAD[0]}={BAD[1]}"
    return {key: run([str(DRIVER), str(folder), bad]) for key, folder in unzipped.items()}


@pytest.fixture(scope="session")
def windows_runs(wine, unzipped) -> dict[tuple[str, int], dict]:
    assert WINDOWS_DRIVER.is_file(), f"{WINDOWS_DRIVER} is missing: build with `make fmus`"
    # Wine maps the Unix root to drive Z:
    return {
        key: wine.run(WINDOWS_DRIVER, "Z:" + str(folder).replace("/", "\\"), f"{BAD[0]}={BAD[1]}")
        for key, folder in unzipped.items()
    }


CASES = [(name, version) for name in MODELS for version in VERSIONS]
IDS = [f"{name}-fmi{version}" for name, version in CASES]


# ------------------------------------------------------------------ the archives


def expected_binaries(name: str, version: int) -> list[str]:
    folders = {BINARY_DIR[version]: "so"}
    if WINDOWS_BUILT:
        folders[WINDOWS_BINARY_DIR[version]] = "dll"
    if MACOS_BUILT:
        folders.update(dict.fromkeys(MACOS_DIRS[version], "dylib"))
    return sorted(f"binaries/{folder}/{name}.{suffix}" for folder, suffix in folders.items())


@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_archive_holds_the_binaries_of_every_platform(name, version):
    path = built(name, version)
    names = zipfile.ZipFile(path).namelist()
    binaries = sorted(n for n in names if n.startswith("binaries/") and not n.endswith("/"))
    assert binaries == expected_binaries(name, version)
    platforms = {"linux64"} | ({"win64"} if WINDOWS_BUILT else set())
    platforms |= {"darwin64"} if MACOS_BUILT else set()  # fmpy's name for every macOS folder
    assert set(fmpy.supported_platforms(str(path))) == platforms


def dll_table(name: str, version: int, tmp_path: Path) -> str:
    dll = tmp_path / f"{name}.dll"
    dll.write_bytes(
        zipfile.ZipFile(built(name, version)).read(
            f"binaries/{WINDOWS_BINARY_DIR[version]}/{name}.dll"
        )
    )
    assert shutil.which(OBJDUMP), f"{OBJDUMP} is missing: install gcc-mingw-w64-x86-64"
    return subprocess.run(
        [OBJDUMP, "-p", str(dll)], capture_output=True, text=True, check=True
    ).stdout


@windows_only
@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_windows_dll_is_self_contained_and_exports_only_fmi_functions(name, version, tmp_path):
    table = dll_table(name, version, tmp_path)
    assert "file format pei-x86-64" in table
    imports = {
        line.split(":", 1)[1].strip().lower() for line in table.splitlines() if "DLL Name:" in line
    }
    assert imports and imports <= SYSTEM_DLLS, imports - SYSTEM_DLLS  # no libgcc_s, no winpthread
    names = table.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    exported = {line.split("]")[-1].strip() for line in names.splitlines() if "]" in line}
    assert exported == co_simulation_functions(version), exported ^ co_simulation_functions(version)


@macos_only
@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_macos_dylibs_link_only_libsystem_and_export_only_fmi_functions(name, version):
    archive = zipfile.ZipFile(built(name, version))
    exports = {"_" + f for f in co_simulation_functions(version)} | LINKER_SYMBOLS
    for folder, cpus in MACOS_DIRS[version].items():
        data = archive.read(f"binaries/{folder}/{name}.dylib")
        images = [macho.read(image) for image in macho.slices(data)]
        assert [image.cpu for image in images] == [CPU[c] for c in cpus], folder
        for cpu, image in zip(cpus, images, strict=True):
            assert image.filetype == macho.MH_DYLIB
            assert image.dylibs == ["/usr/lib/libSystem.B.dylib"], image.dylibs
            assert image.install_name == f"@rpath/{name}.dylib"
            assert image.min_macos == (11, 0)
            assert image.signed or cpu != "arm64"  # macOS loads only signed arm64 code
            assert image.exports == exports, image.exports ^ exports


def test_binaries_are_reproducible(tmp_path):
    """The Makefile's own rules, run into another folder, give the same bytes: ZeroDynamics
    FMI 3 for Linux, Windows and macOS arm64, and its FMI 2 universal macOS file."""
    out = tmp_path / "fmus"
    members = {"obj/ZeroDynamics/fmi3.so": "binaries/x86_64-linux/ZeroDynamics.so"}
    if WINDOWS_BUILT:
        members["obj-win64/ZeroDynamics/fmi3.dll"] = "binaries/x86_64-windows/ZeroDynamics.dll"
    if MACOS_BUILT:
        members["obj-macos-aarch64/ZeroDynamics/fmi3.dylib"] = (
            "binaries/aarch64-darwin/ZeroDynamics.dylib"
        )
        members["obj-macos/ZeroDynamics/fmi2.dylib"] = "binaries/darwin64/ZeroDynamics.dylib"
    make = subprocess.run(
        [
            "make",
            "-s",
            "-j2",
            "-C",
            str(ROOT / "fmus"),
            f"OUT={out}",
            f"PYTHON={sys.executable}",
            f"WINDOWS={int(WINDOWS_BUILT)}",
            f"MACOS={int(MACOS_BUILT)}",
            *(str(out / target) for target in members),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert make.returncode == 0, make.stdout[-2000:] + make.stderr[-2000:]
    for target, member in members.items():
        version = 2 if "fmi2" in target else 3
        shipped = zipfile.ZipFile(built("ZeroDynamics", version)).read(member)
        assert (out / target).read_bytes() == shipped, f"{target} differs from {member}"


# ------------------------------------------------------------------ the runs


def reference_csv(folder: Path, name: str) -> tuple[list[str], np.ndarray]:
    with open(folder / "documentation" / f"{name}_ref.csv", newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_linux_driver_reproduces_fmpys_reference_result(name, version, unzipped, linux_runs):
    """fmi_run.c drives an FMU exactly as fmpy's simulate_fmu: the archive's reference CSV
    (fmpy, at build time) bitwise, every output, every communication point."""
    result = linux_runs[name, version]
    assert result["fmi"] == version and result["model"] == name and result["status"] == 0
    assert result["binary"] == f"binaries/{BINARY_DIR[version]}/{name}.so"
    names, reference = reference_csv(unzipped[name, version], name)
    rows = np.array(result["rows"], dtype=float)
    assert result["names"] == names and rows.shape == reference.shape and len(rows) > 100
    assert np.array_equal(rows, reference), np.max(np.abs(rows - reference))


def deviations(linux: dict, windows: dict) -> dict[str, float]:
    """max |windows - linux| beyond the noise floor, over the peak |linux| of every output."""
    a, b = np.array(linux["rows"], dtype=float), np.array(windows["rows"], dtype=float)
    peak = np.max(np.abs(a), axis=0)
    index = {n: i for i, n in enumerate(linux["names"])}
    out = {}
    for n, i in index.items():
        scale = peak[index[SCALE_OF[n]]] if n in SCALE_OF and SCALE_OF[n] in index else peak[i]
        diff = float(np.max(np.abs(a[:, i] - b[:, i])))
        out[n] = 0.0 if diff <= NOISE_FLOOR else diff / scale
    return out


@windows_only
@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_windows_binary_under_wine_matches_the_linux_binary(
    name, version, linux_runs, windows_runs
):
    linux, windows = linux_runs[name, version], windows_runs[name, version]
    assert windows["binary"] == f"binaries/{WINDOWS_BINARY_DIR[version]}/{name}.dll"
    assert windows["status"] == linux["status"] == 0
    assert windows["names"] == linux["names"] and len(windows["rows"]) == len(linux["rows"])
    times = [row[0] for row in linux["rows"]]
    assert [row[0] for row in windows["rows"]] == times  # the same communication points
    listed = INTEGRATED.get(name, set())
    assert listed <= set(linux["names"]), listed - set(linux["names"])
    dev = deviations(linux, windows)
    too_far = {n: d for n, d in dev.items() if d > tolerance(name, n)}
    worst = max(dev, key=dev.__getitem__)
    assert not too_far, f"beyond tolerance: {too_far} (worst {worst}: {dev[worst]:.2e})"


@windows_only
@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_bad_parameter_is_the_same_fmi_error_on_windows(name, version, linux_runs, windows_runs):
    """k_b = -0.1 in Initialization Mode: fmiError and the same message on both platforms,
    and the FMU runs again after Reset, bitwise as before."""
    linux, windows = linux_runs[name, version], windows_runs[name, version]
    for result in (linux, windows):
        assert result["bad"]["name"] == BAD[0] and result["bad"]["value"] == BAD[1]
        assert result["bad"]["status"] == 3  # fmi2Error, fmi3Error
        prefix = "fmi3SetFloat64" if str(version).endswith("3") else "fmi2SetReal"
        assert result["bad"]["messages"] == [f"{prefix}: {BAD[2]}"]
        assert result["rerun_status"] == 0 and result["rerun_identical"] is True


# ------------------------------------------------------------------ a mechanism, its description

PENDUBOT = FMU_DIR / "pendubot"  # make fmus MECHANISM=configs/mechanisms/pendubot.toml


@windows_only
@pytest.mark.parametrize("name,version", CASES, ids=IDS)
def test_pendubot_binaries_of_every_platform_and_windows_under_wine(name, version, wine, tmp_path):
    """The FMUs built from configs/mechanisms/pendubot.toml on the generic kernel: every
    platform's binary in the archive, and the Windows one under Wine as the Linux one (the
    same tolerances), a refused k_1 the same FMI error on both."""
    fmu = PENDUBOT / f"fmi{version}" / f"{name}.fmu"
    if not fmu.exists():
        pytest.skip(f"{fmu} is not built (make mechanism-fmus)")
    with zipfile.ZipFile(fmu) as z:
        listed = sorted(
            n for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")
        )
        z.extractall(tmp_path)
    assert listed == expected_binaries(name, version)
    bad = "k_1=-0.1"
    linux = run([str(DRIVER), str(tmp_path), bad])
    windows = wine.run(WINDOWS_DRIVER, "Z:" + str(tmp_path).replace("/", "\\"), bad)
    assert windows["status"] == linux["status"] == 0
    assert windows["names"] == linux["names"] and len(windows["rows"]) == len(linux["rows"]) > 100
    dev = deviations(linux, windows)
    too_far = {n: d for n, d in dev.items() if d > tolerance(name, n)}
    assert not too_far, too_far
    for result in (linux, windows):
        assert result["bad"]["status"] == 3
        assert "k_1 = -0.1 is outside" in result["bad"]["messages"][0]
        assert result["rerun_status"] == 0 and result["rerun_identical"] is True


# ------------------------------------------------------------------ the FMI headers


def test_vendored_fmi_headers_are_the_official_ones():
    """fmus/include holds the standard's headers as fmpy 0.3.32 ships them, with the licence."""
    fmpy_headers = Path(fmpy.__file__).parent / "c-code"
    vendored = sorted(p.name for p in HEADERS.glob("*.h"))
    assert vendored == [
        "fmi2FunctionTypes.h",
        "fmi2Functions.h",
        "fmi2TypesPlatform.h",
        "fmi3FunctionTypes.h",
        "fmi3Functions.h",
        "fmi3PlatformTypes.h",
    ]
    assert fmpy.__version__ == "0.3.32"
    for header in vendored:
        assert (HEADERS / header).read_bytes() == (fmpy_headers / header).read_bytes(), header
    licence = (HEADERS / "LICENSE.txt").read_text()
    assert 'Modelica Association Project "FMI"' in licence and "BSD 2-Clause" in licence
