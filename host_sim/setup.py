"""The build of the walknet-sim wheel (`pip install ./host_sim`, `make wheel`): the package and,
as its data under walknet_sim/_data/ in the checkout's own layout (paths.py), what it needs
from the rest of the checkout:

    can_protocol/walknet.dbc                 the DBC
    firmware/...(*.h), calibration.toml      the public headers, the host port's, the bootloader's, the board's
    tools/leg_config.py                      the config page packer (walknet-flash rig)
    build/gen/walknet_dbc.h                  the codec generated from the DBC here, at build time
    build/host/libwalknet.so                 the firmware's host library, compiled here
    build/boot/libwnboot.so                  the host bootloader (walknet-flash rig), compiled here
    cdefs/                                   the headers as cffi reads them (cheaders.py), so that
                                             the installed package needs no C compiler

The sources and flags come from the Makefile (`make wheel-vars`): the lists are written once.
The wheel is built from a checkout (it needs firmware/ beside host_sim/, make, a C compiler);
an sdist alone cannot build it. An editable install (the Makefile's) builds nothing here:
there the package uses the checkout's build/.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DATA_FILES = ["can_protocol/walknet.dbc", "firmware/include/walknet/*.h", "firmware/port/host/host_api.h",
              "firmware/boot/*.h", "firmware/boot/host/*.h", "firmware/port/stm32f103/*.h",
              "firmware/port/stm32f103/calibration.toml", "tools/leg_config.py", "LICENSE"]
# What the package preprocesses (cheaders.preprocess), run once here to fill cdefs/.
CDEF_CALLS = """
from walknet_sim import firmware
from walknet_sim.flash import bootlib, contract, hostrig
from walknet_sim.board import config_page
firmware.make_cdef(); bootlib.make_cdef(); contract.constants(); config_page.board_ffi(); hostrig.config_page("L1")
fw = firmware.Firmware()   # loads the library just built and checks its layout against the cdefs
bootlib.ffi_and_lib()
"""


def _say(tag: str, what: str) -> None:
    print(f"  {tag:<7} {what}", flush=True)


def _run(args, **kw):
    r = subprocess.run(args, capture_output=True, text=True, **kw)
    if r.returncode:
        sys.exit(f"walknet-sim build: {' '.join(map(str, args))} failed:\n{r.stdout}{r.stderr}")
    return r.stdout


class BuildPyWithFirmware(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        if not (ROOT / "firmware" / "core").is_dir() or not (ROOT / "Makefile").is_file():
            sys.exit("walknet-sim build: the wheel is built from a checkout of the Walknet project "
                     f"(firmware/ beside host_sim/, not found at {ROOT}): pip install ./host_sim there")
        tmp = Path(self.get_finalized_command("build").build_temp).resolve() / "walknet"
        data = Path(self.build_lib).resolve() / "walknet_sim" / "_data"
        shutil.rmtree(data, ignore_errors=True)
        self.build_firmware(tmp, data)

    def build_firmware(self, tmp: Path, data: Path) -> None:
        shutil.rmtree(tmp, ignore_errors=True)
        gen = tmp / "gen"
        _say("GEN", "walknet_dbc.{h,c}")
        _run([sys.executable, str(ROOT / "can_protocol/tools/gen_codec.py"), str(ROOT / "can_protocol/walknet.dbc"),
              str(gen)])
        out = _run(["make", "-s", "--no-print-directory", "-C", str(ROOT), f"BUILD={tmp}", "wheel-vars"])
        v = dict(line.split("=", 1) for line in out.splitlines() if "=" in line)
        cc = os.environ.get("CC", "cc")
        for lib, src, flags in (("host/libwalknet.so", "HOST_SRC", "HOST_CFLAGS"),
                                ("boot/libwnboot.so", "BOOT_SRC", "BOOT_CFLAGS")):
            # -Werror stays the Makefile's: a compiler newer than the project's must not fail an install
            cflags = [f for f in shlex.split(v[flags]) if f != "-Werror"]
            objs = []
            for s in shlex.split(v[src]):
                o = tmp / "obj" / lib.split("/")[0] / (Path(s).relative_to(tmp) if s.startswith(str(tmp)) else s)
                o = o.with_suffix(".o")
                o.parent.mkdir(parents=True, exist_ok=True)
                _say("CC", s)
                _run([cc, *cflags, "-c", s, "-o", str(o)], cwd=ROOT)
                objs.append(str(o))
            dest = data / "build" / lib
            dest.parent.mkdir(parents=True, exist_ok=True)
            _say("LD", f"walknet_sim/_data/build/{lib}")
            _run([cc, "-shared", "-o", str(dest), *objs])
        (data / "build" / "gen").mkdir(parents=True, exist_ok=True)
        shutil.copy2(gen / "walknet_dbc.h", data / "build" / "gen" / "walknet_dbc.h")
        for pattern in DATA_FILES:
            for f in sorted(ROOT.glob(pattern)):
                dest = data / f.relative_to(ROOT)
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, dest)
        _say("CDEF", "walknet_sim/_data/cdefs/")
        # PYTHONPATH: pip's isolated build environment is on it; the source package goes first
        pythonpath = os.pathsep.join(p for p in (str(HERE), os.environ.get("PYTHONPATH", "")) if p)
        env = dict(os.environ, PYTHONPATH=pythonpath, WALKNET_CDEF_RECORD=str(data / "cdefs"),
                   WALKNET_BUILD=str(data / "build"))
        _run([sys.executable, "-c", CDEF_CALLS], env=env)


class BinaryDistribution(Distribution):
    """The wheel holds compiled libraries: a platform wheel, not py3-none-any."""

    def has_ext_modules(self):
        return True


setup(cmdclass={"build_py": BuildPyWithFirmware}, distclass=BinaryDistribution)
