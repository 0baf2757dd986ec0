# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf build``: the extension zips, one per platform, each bundling the
OpenImageIO wheels for its platform, one per Python that Blender runs.

Blender installs an extension's wheels from the ``wheels = [...]`` of its
manifest, and ``blender_ext.py build --split-platforms`` writes one zip per
entry of ``platforms`` holding only that platform's wheels. The wheels are
not committed: the build fetches them from PyPI (pip, into ``.whl/``),
checks each against the hash pinned below, and stages a copy of the
extension whose manifest lists them. The tree's own manifest lists none, so
the development checkout (``./sdf``, whose venv has OpenImageIO) installs
nothing into Blender's user folders.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CACHE = os.path.join(ROOT, ".whl")
# What the zip holds (the manifest's [build] excludes still apply).
SHIPPED = ("blender_manifest.toml", "__init__.py", "addon", "glsl")

OIIO_VERSION = "3.0.21.0"  # the launcher's pin (REQS in ./sdf), for Python 3.11
# Blender 5.3's colour management config is OCIO 2.5, which the OCIO 2.4 inside
# OpenImageIO 3.0 cannot read; 3.2 reads it (and every cp313 Blender runs 5.1 on)
OIIO_VERSION_313 = "3.2.2.0"
# Blender's platform name -> {Python version: (pip's platform tag, wheel file, its sha256 on PyPI)}.
# Blender 4.2 to 5.0 run Python 3.11, and 5.1 onwards (with Linux distributions'
# builds such as Debian's 4.3) run 3.13: each zip holds both wheels, and
# Blender installs the one its Python takes.
PYTHONS = ("3.11", "3.13")
WHEELS = {
    "linux-x64": {
        "3.11": ("manylinux_2_28_x86_64",
                 f"openimageio-{OIIO_VERSION}-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl",
                 "26e9183ec3538481b3bf194c6614a79cc19021c80472e10c2f003cd928aca70d"),
        "3.13": ("manylinux_2_28_x86_64", f"openimageio-{OIIO_VERSION_313}-cp313-cp313-manylinux_2_28_x86_64.whl",
                 "7b0b0c62342325ea1acc8e6343e12e52e1686985af4a5c43f9e54b173b3bbed7")},
    "linux-arm64": {
        "3.11": ("manylinux2014_aarch64",
                 f"openimageio-{OIIO_VERSION}-cp311-cp311-manylinux_2_17_aarch64.manylinux2014_aarch64.whl",
                 "b0d1102e17b556d568473369e86d5f4b5514761e80ac2276a4b0db70c6b40cb3"),
        "3.13": ("manylinux_2_28_aarch64", f"openimageio-{OIIO_VERSION_313}-cp313-cp313-manylinux_2_28_aarch64.whl",
                 "cb219400b3966e1bb89111c19d70d0a7d80b5b6922460a7c4173372ad5d857e3")},
    "macos-arm64": {
        "3.11": ("macosx_11_0_arm64", f"openimageio-{OIIO_VERSION}-cp311-cp311-macosx_11_0_arm64.whl",
                 "89d16341459fd3e7be12f1f2e4f730df6bb3a4aae351dc8691dec1a535bbbabd"),
        "3.13": ("macosx_11_0_arm64", f"openimageio-{OIIO_VERSION_313}-cp313-cp313-macosx_11_0_arm64.whl",
                 "44706be7dc53a991afa3e07423b8bf17aaa7eea43e87915b823c26fe8bb1fc86")},
    "macos-x64": {
        "3.11": ("macosx_10_15_x86_64", f"openimageio-{OIIO_VERSION}-cp311-cp311-macosx_10_15_x86_64.whl",
                 "83bdd6413321b61875f8f4693c7984c9e67398e8ff6aba54c9d2620d1480f023"),
        "3.13": ("macosx_10_15_x86_64", f"openimageio-{OIIO_VERSION_313}-cp313-cp313-macosx_10_15_x86_64.whl",
                 "4dbc909a38bc06a98a9f25d5060414b48d5fb051ccf5f6b3e34279a8274d505c")},
    "windows-x64": {
        "3.11": ("win_amd64", f"openimageio-{OIIO_VERSION}-cp311-cp311-win_amd64.whl",
                 "ce08e5cf5483b0b066e29b4df725193941a1787ddac6d07aa68b6f436cbbbd7a"),
        "3.13": ("win_amd64", f"openimageio-{OIIO_VERSION_313}-cp313-cp313-win_amd64.whl",
                 "f3d38c001657d9770b63442277a49b854943d0aa9112c33a14a786895006130e")},
}


class BuildError(RuntimeError):
    """A build that cannot go on; the message says why."""


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def fetch_wheel(platform: str, python: str) -> str:
    """The platform's wheel for that Python in the cache, downloaded first if
    missing; its hash checked."""
    tag, name, digest = WHEELS[platform][python]
    version = name.split("-")[1]
    path = os.path.join(CACHE, name)
    if not os.path.isfile(path):
        os.makedirs(CACHE, exist_ok=True)
        got = subprocess.run([sys.executable, "-m", "pip", "download", "--quiet", "--no-deps",
                              "--only-binary=:all:", "--platform", tag, "--python-version", python,
                              "--implementation", "cp", f"OpenImageIO=={version}", "--dest", CACHE],
                             capture_output=True, text=True)
        if got.returncode != 0 or not os.path.isfile(path):
            raise BuildError(f"could not download {name} from PyPI (is the network up?): "
                             f"{(got.stderr or got.stdout).strip().splitlines()[-1:] or ''}")
    if _sha256(path) != digest:
        os.remove(path)
        raise BuildError(f"{name} does not match its pinned sha256 (removed it; run the build again)")
    return path


def staged_manifest(text: str, platforms: list[str]) -> str:
    """The manifest with ``platforms`` and ``wheels`` (top-level keys, so
    before the first table)."""
    keys = ("platforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]\n"
            "wheels = [\n" + "".join(f'  "./wheels/{WHEELS[p][v][1]}",\n' for p in platforms for v in PYTHONS)
            + "]\n\n")
    at = text.index("\n[") + 1
    return text[:at] + keys + text[at:]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sdf build", description="Build the extension zips, one per platform.")
    p.add_argument("--output-dir", default=os.path.join(ROOT, "dist"), help="where the zips go (default dist/)")
    p.add_argument("--platform", action="append", choices=sorted(WHEELS),
                   help="build only for this platform (repeat for several; default all)")
    return p


def main(argv: list[str]) -> int:
    import bpy

    args = _parser().parse_args(argv)
    platforms = args.platform or list(WHEELS)
    out = os.path.abspath(args.output_dir)
    tool = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")
    try:
        wheels = [fetch_wheel(p, v) for p in platforms for v in PYTHONS]
    except BuildError as exc:
        print(f"sdf build: {exc}", file=sys.stderr)
        return 2
    os.makedirs(out, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="sdf-build-") as stage:
        for name in SHIPPED:
            src = os.path.join(ROOT, name)
            if os.path.isdir(src):
                shutil.copytree(src, os.path.join(stage, name), ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy2(src, stage)
        os.makedirs(os.path.join(stage, "wheels"))
        for w in wheels:
            shutil.copy2(w, os.path.join(stage, "wheels"))
        manifest = os.path.join(stage, "blender_manifest.toml")
        with open(manifest, encoding="utf-8") as f:
            text = f.read()
        with open(manifest, "w", encoding="utf-8") as f:
            f.write(staged_manifest(text, platforms))
        built = subprocess.run([sys.executable, tool, "build", "--source-dir", stage, "--output-dir", out,
                                "--split-platforms"])
    if built.returncode != 0:
        print("sdf build: Blender's extension tool refused the build (its message is above)", file=sys.stderr)
        return 2
    zips = [zip_name(text, p) for p in platforms]
    for name in zips:
        checked = subprocess.run([sys.executable, tool, "validate", os.path.join(out, name)],
                                 capture_output=True, text=True)
        if checked.returncode != 0:
            print(f"sdf build: {name} does not validate:\n{checked.stdout}{checked.stderr}", file=sys.stderr)
            return 2
    print(f"sdf build: wrote {', '.join(os.path.join(out, z) for z in zips)}; install the one for your "
          "platform in Blender with Preferences > Get Extensions > Install from Disk")
    return 0


def zip_name(manifest: str, platform: str) -> str:
    """The file name blender_ext.py gives a platform's zip."""
    data = tomllib.loads(manifest)
    return f"{data['id']}-{data['version']}-{platform.replace('-', '_')}.zip"


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
