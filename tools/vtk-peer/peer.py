"""The peer comparison (see ./run): one `loupe bench` result's scene
rendered with VTK's vtkGPUVolumeRayCastMapper and with Loupe, in one run,
timed alternately; prints the frame-time ratio and the image difference.

The scene comes from the JSON: the volume file, its index-to-patient affine
(the vtkVolume's user matrix, so VTK renders the same patient space), the
transfer function (raw values: physical = raw * slope + intercept), the
camera, the image size, the step, the opacity unit, the shading and the
early-termination threshold. Loupe's time is `loupe bench` on the same
scene file; its image is `loupe render` without jitter."""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import zlib


def parse_args(argv):
    p = argparse.ArgumentParser(prog="tools/vtk-peer/run", description=__doc__.splitlines()[0])
    p.add_argument("bench_json", help="a loupe bench JSON (schema loupe-bench/1)")
    p.add_argument("--scenario", default="plain", help="which result of the JSON to render (default plain)")
    p.add_argument("--frames", type=int, default=5, help="timed frames each, after one untimed (default 5)")
    p.add_argument("--out", default="out/vtk-peer", help="folder for vtk.png and loupe.png")
    p.add_argument("--check-args", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.frames < 1:
        p.error("--frames: expected at least 1")
    return a


def find_result(bench, scenario):
    if bench.get("schema") != "loupe-bench/1":
        sys.exit(f"expected a loupe-bench/1 JSON, found schema {bench.get('schema')!r}")
    for g in bench.get("groups", []):
        for r in g.get("results", []):
            if r.get("scenario") == scenario:
                return g, r
    sys.exit(f"no result for scenario {scenario!r} in the JSON")


def read_mha(path):
    """A MetaImage written by `loupe convert`: (dims, numpy array x fastest)."""
    import numpy as np

    with open(path, "rb") as f:
        data = f.read()
    header, offset = {}, 0
    while True:
        end = data.index(b"\n", offset)
        key, _, value = data[offset:end].decode().partition("=")
        header[key.strip()] = value.strip()
        offset = end + 1
        if key.strip() == "ElementDataFile":
            break
    types = {"MET_UCHAR": np.uint8, "MET_USHORT": np.uint16, "MET_SHORT": np.int16, "MET_FLOAT": np.float32}
    dims = [int(x) for x in header["DimSize"].split()]
    raw = data[offset:]
    if header.get("CompressedData", "False") == "True":
        raw = zlib.decompress(raw)
    return dims, np.frombuffer(raw, dtype=types[header["ElementType"]]), header["ElementType"]


def vtk_scene(scene, mha):
    import vtk
    from vtk.util import numpy_support

    dims, voxels, _ = read_mha(mha)
    image = vtk.vtkImageData()
    image.SetDimensions(*dims)
    image.GetPointData().SetScalars(numpy_support.numpy_to_vtk(voxels, deep=True))
    vol = scene["volume"]
    slope, intercept = vol["slope"], vol["intercept"]
    raw = lambda x: (x - intercept) / slope
    color = vtk.vtkColorTransferFunction()
    for x, r, g, b in scene["transfer"]["color"]:
        color.AddRGBPoint(raw(x), r, g, b)
    opacity = vtk.vtkPiecewiseFunction()
    for x, a in scene["transfer"]["opacity"]:
        opacity.AddPoint(raw(x), a)
    q = scene["quality"]
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetInterpolationTypeToLinear()
    # Index space is the texture's: its unit is one voxel, so the opacity
    # unit and the step are given in voxels of the smallest spacing, as
    # Loupe's step is.
    spacing = min(vol["spacing_mm"])
    prop.SetScalarOpacityUnitDistance(q["opacity_unit_mm"] / spacing)
    if q.get("shading"):
        ambient, diffuse, specular, shininess = q["shading"]
        prop.ShadeOn()
        prop.SetAmbient(ambient)
        prop.SetDiffuse(diffuse)
        prop.SetSpecular(specular)
        prop.SetSpecularPower(shininess)
    mapper = vtk.vtkGPUVolumeRayCastMapper()
    mapper.SetInputData(image)
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(q["step_voxels"])
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    m = vtk.vtkMatrix4x4()
    a = vol["index_to_patient"]  # column-major
    for i in range(4):
        for j in range(4):
            m.SetElement(i, j, a[j * 4 + i])
    volume.SetUserMatrix(m)
    ren = vtk.vtkRenderer()
    ren.AddVolume(volume)
    ren.SetBackground(0, 0, 0)
    ren.SetTwoSidedLighting(True)
    ren.LightFollowCameraOn()
    cam = ren.GetActiveCamera()
    c = scene["camera"]
    cam.SetPosition(*c["eye"])
    cam.SetFocalPoint(*c["target"])
    cam.SetViewUp(*c["up"])
    proj = c["projection"]
    if proj["kind"] == "perspective":
        cam.SetViewAngle(proj["fov_y_deg"])
    else:
        cam.ParallelProjectionOn()
        cam.SetParallelScale(proj["height_mm"] / 2)
    ren.ResetCameraClippingRange()
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(scene["width"], scene["height"])
    win.AddRenderer(ren)
    return win


def vtk_frames(win, frames):
    """Milliseconds per frame (glFinish'd by the read back), after one untimed."""
    import vtk

    times = []
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.SetInputBufferTypeToRGBA()
    for i in range(frames + 1):
        win.Modified()
        t = time.perf_counter()
        win.Render()
        grab.Modified()
        grab.Update()
        if i > 0:
            times.append((time.perf_counter() - t) * 1e3)
    return times, grab.GetOutput()


def rgb_of_vtk(image):
    import numpy as np
    from vtk.util import numpy_support

    # VTK's rows run from the bottom.
    w, h, _ = image.GetDimensions()
    a = numpy_support.vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)[::-1, :, :3]
    return a.astype(np.float64) / 255.0


def read_png_rgb(path):
    """A PNG as rows from the top, RGB in [0, 1]."""
    import vtk

    r = vtk.vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    return rgb_of_vtk(r.GetOutput())


def loupe_times(scene_file, scenario, frames, tmp):
    out = os.path.join(tmp, "loupe.json")
    cmd = [os.environ["LOUPE"], "bench", "--scene", scene_file, "--scenario", scenario,
           "--frames", str(frames), "--warmup", "1", "--json", out]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    _, r = find_result(json.load(open(out)), scenario)
    return r["metrics"]["gpu_frame"]["median"]


def median(xs):
    s = sorted(xs)
    return s[len(s) // 2] if len(s) % 2 else 0.5 * (s[len(s) // 2 - 1] + s[len(s) // 2])


def main(argv):
    a = parse_args(argv)
    bench = json.load(open(a.bench_json))
    group, result = find_result(bench, a.scenario)
    if a.check_args:
        print(f"{a.bench_json}: scenario {a.scenario}, {a.frames} frames, out {a.out}")
        return
    scene = result["scene"]
    source = scene["volume"]["source"]
    if source.startswith("phantom:"):
        sys.exit("the built-in phantom has no file VTK can read; save a scene's volume with `loupe convert` first")
    scene_file = (group.get("scene_file") or {}).get("path")
    if not scene_file or not os.path.exists(scene_file):
        sys.exit(f"the JSON's scene file {scene_file!r} is not here: run from the folder `loupe bench` ran in")
    os.makedirs(a.out, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        mha = os.path.join(tmp, "volume.mha")
        subprocess.run([os.environ["LOUPE"], "convert", source, mha], check=True, stdout=subprocess.DEVNULL)
        win = vtk_scene(scene, mha)
        # Alternate, so both see the same machine load.
        vtk_ms, loupe_ms = [], []
        for _ in range(2):
            t, image = vtk_frames(win, a.frames)
            vtk_ms += t
            loupe_ms.append(loupe_times(scene_file, a.scenario, a.frames, tmp))
        loupe_png = os.path.join(a.out, "loupe.png")
        subprocess.run([os.environ["LOUPE"], "render", scene_file, "-o", loupe_png], check=True,
                       stdout=subprocess.DEVNULL)
    import numpy as np

    ours, theirs = read_png_rgb(loupe_png), rgb_of_vtk(image)
    vtk_png = os.path.join(a.out, "vtk.png")
    import vtk

    writer = vtk.vtkPNGWriter()
    writer.SetFileName(vtk_png)
    writer.SetInputData(image)
    writer.Write()
    diff = np.abs(ours - theirs)
    rmse = float(np.sqrt((diff ** 2).mean()))
    v, l = median(vtk_ms), median(loupe_ms)
    print(f"scene {scene_file} ({scene['width']}x{scene['height']}, step {scene['quality']['step_voxels']} voxels, "
          f"shading {'on' if scene['quality'].get('shading') else 'off'})")
    print(f"VTK vtkGPUVolumeRayCastMapper: {v:.1f} ms/frame (median of {len(vtk_ms)})")
    print(f"Loupe ({a.scenario}): {l:.1f} ms/frame (GPU, median of {len(loupe_ms)} runs' medians)")
    print(f"ratio VTK / Loupe: {v / l:.2f}")
    print(f"image difference (RGB, 0..1): RMSE {rmse:.4f}, mean {diff.mean():.4f}, max {diff.max():.3f}")
    print(f"images: {loupe_png}, {vtk_png}")


if __name__ == "__main__":
    main(sys.argv[1:])
