# SPDX-License-Identifier: GPL-3.0-or-later
"""The extension builds and validates with Blender's own tool, and the built
zip installs into bpy as an extension that registers and unregisters cleanly."""
from __future__ import annotations

import glob
import os
import subprocess
import sys
import textwrap
import zipfile

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BLENDER_EXT = os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")

INSTALL = textwrap.dedent("""
    import importlib.abc, importlib.machinery, sys

    class OnlyBundled(importlib.abc.MetaPathFinder):
        # a Blender whose Python has no OpenImageIO but the extension's wheel
        def find_spec(self, name, path, target=None):
            if name != "OpenImageIO":
                return None
            for folder in sys.path:
                if "/extensions/.local/" in folder:
                    return importlib.machinery.PathFinder.find_spec(name, [folder])
            raise ModuleNotFoundError("no OpenImageIO: the extension's wheel is not installed")

    sys.meta_path.insert(0, OnlyBundled())
    import tempfile, bpy
    zip_path = sys.argv[-1]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    repo = bpy.context.preferences.extensions.repos.new(
        name="sdf_zip", module="sdf_zip", custom_directory=tempfile.mkdtemp(), source="USER")
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="sdf_zip", enable_on_install=True)
    assert "bl_ext.sdf_zip.sdf_render" in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
    assert hasattr(bpy.types.Object, "sdf") and hasattr(bpy.types.Scene, "sdf")
    assert hasattr(bpy.ops.sdf, "bake") and bpy.ops.sdf.bake.get_rna_type().name == "Bake SDF Frame"
    bpy.ops.preferences.addon_disable(module="bl_ext.sdf_zip.sdf_render")
    assert not hasattr(bpy.types.Object, "sdf"), "unregister left obj.sdf behind"
    bpy.ops.preferences.addon_enable(module="bl_ext.sdf_zip.sdf_render")
    assert hasattr(bpy.types.Object, "sdf")
    # and it renders: a ball before the camera, baked by the installed copy
    import importlib, os
    importlib.import_module("bl_ext.sdf_zip.sdf_render.addon.gpu.context").ensure_gpu()
    scene = bpy.context.scene
    ball = bpy.data.objects.new("Ball", None)
    scene.collection.objects.link(ball)
    ball.sdf.kind, ball.sdf.primitive = "PRIMITIVE", "SPHERE"
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0.0, -6.0, 0.0), (1.5707963, 0.0, 0.0)
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    out = os.path.join(tempfile.mkdtemp(), "ball.exr")
    assert bpy.ops.sdf.bake(filepath=out) == {"FINISHED"}
    import OpenImageIO as oiio
    # the bundled wheel, installed into Blender's user extensions folder, comes first
    assert oiio.__file__.startswith(os.environ["BLENDER_USER_RESOURCES"]), oiio.__file__
    img = oiio.ImageInput.open(out)
    z = img.read_image(oiio.FLOAT)[..., list(img.spec().channelnames).index("Z")]
    hit = (z < 1e9).mean()
    assert 0.05 < hit < 0.5, hit  # a unit ball 6 units away at 64x48
    print("INSTALL-OK")
""")


def test_build_validate_install(tmp_path):
    """./sdf build writes one zip per platform asked for, each holding only
    what runs (the manifest, the add-on, its GLSL) and its own platform's
    OpenImageIO wheels, for Python 3.11 and 3.13; it validates, installs into bpy (the wheel into the
    user's extensions folder, here a temporary one) and bakes a frame."""
    build = subprocess.run([os.path.join(ROOT, "sdf"), "build", "--output-dir", str(tmp_path),
                            "--platform", "linux-x64", "--platform", "windows-x64"],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    assert "sdf build: wrote" in build.stdout and "Install from Disk" in build.stdout
    zips = sorted(glob.glob(str(tmp_path / "*.zip")))
    assert [os.path.basename(z) for z in zips] == ["sdf_render-0.1.0-linux_x64.zip", "sdf_render-0.1.0-windows_x64.zip"]
    for zip_path, tag in zip(zips, ("manylinux_2_28_x86_64", "win_amd64")):
        names = zipfile.ZipFile(zip_path).namelist()
        assert "blender_manifest.toml" in names and "__init__.py" in names
        assert "glsl/sd_sphere.glsl" in names and "addon/core/codegen.py" in names
        assert {n.split("/")[0] for n in names} == {"blender_manifest.toml", "__init__.py", "addon", "glsl", "wheels"}
        # one wheel per Python that Blender runs: 3.11 (4.2 to 5.0) and 3.13 (5.1 on)
        wheels = sorted(n for n in names if n.startswith("wheels/"))
        assert [w.split("-")[2] for w in wheels] == ["cp311", "cp313"], wheels
        assert all(w.startswith("wheels/openimageio-") and tag in w for w in wheels), wheels
        manifest = zipfile.ZipFile(zip_path).read("blender_manifest.toml").decode()
        assert all(f'"./{w}"' in manifest for w in wheels)
        val = subprocess.run([sys.executable, BLENDER_EXT, "validate", zip_path], capture_output=True, text=True)
        assert val.returncode == 0, val.stdout + val.stderr
    script = tmp_path / "install.py"
    script.write_text(INSTALL)
    user = tmp_path / "user"
    user.mkdir()
    res = subprocess.run([sys.executable, str(script), zips[0]], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "BLENDER_USER_RESOURCES": str(user)})
    assert "INSTALL-OK" in res.stdout, res.stdout[-3000:] + res.stderr[-3000:]


def test_the_tree_manifest_lists_no_wheels():
    """The development checkout is enabled straight from this tree: its
    manifest names no wheels (the build adds them), so enabling it never
    installs anything into Blender's user folders."""
    with open(os.path.join(ROOT, "blender_manifest.toml"), encoding="utf-8") as f:
        text = f.read()
    assert "wheels" not in text and "platforms" not in text


def test_sources_use_relative_imports():
    """The extension is imported as bl_ext.<repo>.sdf_render: no absolute self-imports."""
    for path in glob.glob(os.path.join(ROOT, "addon", "**", "*.py"), recursive=True) + [os.path.join(ROOT, "__init__.py")]:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        assert "import addon" not in text and "from addon" not in text, path
        assert "sdf_render." not in text.replace('"sdf_render"', ""), path
