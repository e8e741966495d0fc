#!/usr/bin/env python3
"""mkinitramfs.py - the initramfs of the SocketCAN test VM (docs/socketcan.md).

    mkinitramfs.py KERNEL_ROOT OUT.cpio INIT BUSYBOX MODULE...

KERNEL_ROOT is the unpacked (dpkg -x) Debian kernel package; MODULE names a module by its
name (vcan, can_raw, 9p, ...). Every module is taken with the modules it depends on, read from
the `depends=` entry of its .modinfo section (the package carries no modules.dep, and this
host has no depmod), and /modules lists them in load order (dependencies first) for the init
script's insmod. The archive is a plain newc cpio (what the kernel unpacks), written here
because the host has no cpio tool; entries are sorted and stamped with mtime 0, so the same
inputs give the same bytes.
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path


def modinfo(ko: Path) -> dict[str, str]:
    """key=value strings of a module's .modinfo ELF section (64-bit little-endian ELF)."""
    b = ko.read_bytes()
    if b[:4] != b"\x7fELF" or b[4] != 2 or b[5] != 1:
        raise SystemExit(f"mkinitramfs: {ko} is not a 64-bit little-endian ELF module "
                         "(compressed modules are not handled)")
    shoff, = struct.unpack_from("<Q", b, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", b, 0x3A)

    def section(i):
        name, _type, _flags, _addr, off, size = struct.unpack_from("<IIQQQQ", b, shoff + i * shentsize)
        return name, off, size

    _n, stroff, _s = section(shstrndx)
    for i in range(shnum):
        name, off, size = section(i)
        end = b.index(b"\0", stroff + name)
        if b[stroff + name:end] == b".modinfo":
            out = {}
            for item in b[off:off + size].split(b"\0"):
                if b"=" in item:
                    k, v = item.decode("utf-8", "replace").split("=", 1)
                    out.setdefault(k, v)
            return out
    raise SystemExit(f"mkinitramfs: {ko} has no .modinfo section")


def load_order(kroot: Path, wanted: list[str]) -> list[Path]:
    """The module files of `wanted` and their dependencies, dependencies first."""
    by_name: dict[str, Path] = {}
    for ko in kroot.glob("lib/modules/*/kernel/**/*.ko"):
        by_name[ko.stem.replace("-", "_")] = ko
    order: list[Path] = []
    seen: set[str] = set()

    def visit(name: str, chain: tuple[str, ...]) -> None:
        key = name.replace("-", "_")
        if key in seen:
            return
        if key not in by_name:
            raise SystemExit(f"mkinitramfs: module {name} (needed by {' <- '.join(chain) or 'the VM'}) "
                             f"is not in {kroot}; is this the standard (not the cloud) kernel?")
        seen.add(key)
        deps = modinfo(by_name[key]).get("depends", "")
        for dep in filter(None, deps.split(",")):
            visit(dep, chain + (name,))
        order.append(by_name[key])

    for name in wanted:
        visit(name, ())
    return order


def cpio_newc(entries: list[tuple[str, int, bytes]]) -> bytes:
    """entries: (path, mode, data); a symlink's data is its target."""
    out = bytearray()
    for ino, (name, mode, data) in enumerate(entries + [("TRAILER!!!", 0, b"")], start=1):
        nb = name.encode() + b"\0"
        hdr = "070701" + "".join(f"{v:08X}" for v in (
            ino if name != "TRAILER!!!" else 0, mode, 0, 0, 1, 0, len(data), 0, 0, 0, 0, len(nb), 0))
        out += hdr.encode() + nb
        out += b"\0" * (-len(out) % 4)
        out += data
        out += b"\0" * (-len(out) % 4)
    return bytes(out)


def main(argv: list[str]) -> int:
    if len(argv) < 5:
        print(__doc__, file=sys.stderr)
        return 1
    kroot, out, init, busybox = Path(argv[0]), Path(argv[1]), Path(argv[2]), Path(argv[3])
    mods = load_order(kroot, argv[4:])
    d, f, x, ln = 0o040755, 0o100644, 0o100755, 0o120777
    entries = [(p, d, b"") for p in ("bin", "dev", "proc", "sys", "lib", "lib/modules", "host",
                                     "results", "tmp")]
    entries += [("bin/busybox", x, busybox.read_bytes()), ("bin/sh", ln, b"busybox"),
                ("init", x, init.read_bytes())]
    entries += [(f"lib/modules/{m.name}", f, m.read_bytes()) for m in mods]
    entries.append(("modules", f, "".join(f"{m.name}\n" for m in mods).encode()))
    out.write_bytes(cpio_newc(sorted(entries)))
    print(f"mkinitramfs: {out} ({out.stat().st_size // 1024} KiB): "
          + " ".join(m.stem for m in mods))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
