"""Times ParaView drawing a point cloud: the peer figure for Tessera's points.

Run with ParaView's batch interpreter (it needs an X display: Debian's
ParaView 5.11 makes its offscreen context through GLX; scripts/bench_peer.sh
starts an Xvfb when there is none):

    pvbatch --force-offscreen-rendering bench/peer/paraview_points.py \
        --ply shells_knot.ply --size 2560x2048 --frames 10 --out out/peer/run

For each mode asked for (--modes, default both):

  points    the 'Points' representation, point size 1: one pixel a point
            (holes between the points where they are sparser than pixels);
  gaussian  the 'Point Gaussian' representation with ParaView's default
            shader preset ('Sphere': an opaque shaded disc a point; another
            with --gaussian-preset), of radius --gaussian-radius, by default
            the file's `comment mean_spacing` (shells_knot.py writes it),
            else sqrt(bounding-box surface / N).

Both draw the file's uchar RGB as it is (MapScalars off); the view keeps
ParaView's other defaults (FXAA on) less the orientation axes.

What is timed, each on its own, with time.perf_counter():

  read      PLYReader.UpdatePipeline(): parsing the file into a vtkPolyData
            (from the page cache when the file was just written).
  convert   ConvertToPointCloud.UpdatePipeline(). ParaView's PLY reader
            makes points but no cells for a PLY without faces, and the
            'Points' representation draws cells (the points of its vertex,
            line and polygon cells), so the reader's output draws nothing as
            points. The filter adds one poly-vertex cell holding every point
            (N vertex cells would cost twice the ids and draw the same).
            'Point Gaussian' draws the points with or without cells; it gets
            the same converted input, so that both modes draw the same data.
            --no-convert draws the reader's output as it is (convert 0 s).
  frames    K frames of an orbit: the camera set by ResetCamera() (the
            data's bounding sphere fitted to the view), raised 20 degrees
            and moved --zoom times closer (default 1), then turned 360/K
            degrees in azimuth about the data's centre each frame. A frame
            is Render() on the view (a still, full-resolution render; pvbatch
            has no level of detail) followed by glFinish() on its render
            window (WaitForCompletion()), so the time is the drawing done,
            not just queued; it does not include reading the image back.
            The first frame also builds the representation (ParaView's
            geometry filter, the mapper's buffers and their upload, the
            shaders) and is reported on its own, with the median of the
            other K-1. A mode stops after a frame over --max-frame-s.

The last frame of each mode is saved as <out>/paraview_<mode>.png (by
SaveScreenshot, which draws it again; not timed), and the share of its
pixels that differ from the background is recorded (covered_share: 0 when
nothing was drawn). The figures go to <out>/paraview_<mode>.json, one file a
mode, so that runs of one mode a process can be merged by peer_table.py, and
are printed as peer_table.py's table. Peak resident memory (getrusage) is
recorded after the read, after the conversion and after each mode.
"""

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import time

from paraview import servermanager
from paraview.simple import (ColorBy, ConvertToPointCloud, CreateView, Hide, PLYReader, Render,
                             ResetCamera, SaveScreenshot, Show)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from peer_table import format_table  # noqa: E402  (beside this file)

MODES = {
    "points": "Points",
    "gaussian": "Point Gaussian",
}


def peak_rss_mib():
    """This process's peak resident set so far (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def current_rss_mib():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def ply_header(path):
    """The PLY's vertex count and its `comment mean_spacing` (or None)."""
    n, spacing = None, None
    with open(path, "rb") as f:
        for raw in f:
            line = raw.decode("ascii", "replace").strip()
            words = line.split()
            if words[:2] == ["element", "vertex"]:
                n = int(words[2])
            elif words[:2] == ["comment", "mean_spacing"]:
                spacing = float(words[2])
            elif line == "end_header":
                break
    return n, spacing


def default_radius(bounds, n, spacing):
    """The Gaussian radius: the file's mean spacing, else an estimate that
    takes the n points to cover the surface of their bounding box."""
    if spacing:
        return spacing, "mean spacing from the PLY header"
    dx, dy, dz = bounds[1] - bounds[0], bounds[3] - bounds[2], bounds[5] - bounds[4]
    area = 2.0 * (dx * dy + dy * dz + dz * dx)
    return (area / max(n, 1)) ** 0.5, "sqrt(bounding-box surface / N)"


def renderer_info(view):
    """OpenGL vendor, renderer and version strings of the view's context."""
    info = {}
    report = view.GetRenderWindow().ReportCapabilities() or ""
    for line in report.splitlines():
        for key in ("vendor", "renderer", "version"):
            tag = f"OpenGL {key} string:"
            if line.startswith(tag):
                info[key] = line[len(tag):].strip()
    return info


def read_png(path):
    """An RGB PNG as a (height, width, 3) uint8 array."""
    from vtkmodules.vtkIOImage import vtkPNGReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
    png = vtkPNGReader()
    png.SetFileName(path)
    png.Update()
    image = png.GetOutput()
    w, h, _ = image.GetDimensions()
    pixels = vtk_to_numpy(image.GetPointData().GetScalars())
    return pixels.reshape(h, w, -1)[:, :, :3]


def background_rgb(view, out):
    """The view's background as it lands in a screenshot: the empty view
    saved small, its first pixel."""
    path = os.path.join(out, ".background.png")
    SaveScreenshot(path, view, ImageResolution=[16, 16], TransparentBackground=0)
    rgb = read_png(path)[0, 0].copy()
    os.remove(path)
    return rgb


def covered_share(path, background):
    """The share of an image's pixels that are not the background: a check
    that the mode drew something (0 when it drew nothing)."""
    import numpy as np
    pixels = read_png(path)
    return float(np.mean(np.any(pixels != background, axis=2)))


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_mode(mode, source, view, args, radius, n_points):
    rep = Show(source, view)
    rep.SetRepresentationType(MODES[mode])
    # The file's uchar RGB drawn as it is, not mapped through a colour table.
    ColorBy(rep, ("POINTS", "RGB"))
    rep.MapScalars = 0
    if mode == "points":
        rep.PointSize = 1.0
    else:
        rep.GaussianRadius = radius
        if args.gaussian_preset:
            rep.ShaderPreset = args.gaussian_preset
    settings = {"representation": MODES[mode], "zoom": args.zoom}
    if mode == "points":
        settings["point_size"] = float(rep.PointSize)
    else:
        settings.update(gaussian_radius=float(rep.GaussianRadius),
                        shader_preset=str(rep.ShaderPreset).strip("'"),
                        scale_by_array=bool(rep.ScaleByArray), emissive=bool(rep.Emissive))

    ResetCamera(view)
    camera = view.GetActiveCamera()
    camera.Elevation(20.0)
    camera.OrthogonalizeViewUp()
    camera.Dolly(args.zoom)
    view.CenterOfRotation = camera.GetFocalPoint()
    window = view.GetRenderWindow()

    frames = []
    for i in range(args.frames):
        if i > 0:
            camera.Azimuth(360.0 / args.frames)
        t0 = time.perf_counter()
        Render(view)
        window.WaitForCompletion()  # glFinish(): the frame is drawn
        frames.append(time.perf_counter() - t0)
        print(f"paraview_points: {mode} frame {i}: {1000.0 * frames[-1]:.1f} ms", flush=True)
        if args.max_frame_s and frames[-1] > args.max_frame_s and i + 1 < args.frames:
            print(f"paraview_points: {mode}: a frame took over {args.max_frame_s} s; "
                  f"stopping after {i + 1} frames", flush=True)
            break

    png = os.path.join(args.out, f"paraview_{mode}.png")
    SaveScreenshot(png, view, ImageResolution=list(args.size), TransparentBackground=0)
    Hide(source, view)

    rest = frames[1:]
    return {
        "loadavg_after": list(os.getloadavg()),
        "mode": mode,
        "settings": settings,
        "frames": len(frames),
        "first_frame_ms": 1000.0 * frames[0],
        "median_frame_ms": 1000.0 * statistics.median(rest) if rest else None,
        "min_frame_ms": 1000.0 * min(rest) if rest else None,
        "max_frame_ms": 1000.0 * max(rest) if rest else None,
        "frame_ms": [1000.0 * t for t in frames],
        "points_per_s_median": (n_points / statistics.median(rest)) if rest else None,
        "peak_rss_mib": peak_rss_mib(),
        "image": png,
    }


def parse_size(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH, got {text!r}")
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"expected a positive size, got {text!r}")
    return w, h


def main(argv):
    ap = argparse.ArgumentParser(prog="pvbatch --force-offscreen-rendering paraview_points.py",
                                 description="Time ParaView's 'Points' and 'Point Gaussian' "
                                             "representations drawing a PLY point cloud offscreen.")
    ap.add_argument("--ply", required=True, help="binary or ascii PLY with a vertex element and RGB")
    ap.add_argument("--size", type=parse_size, default=(2560, 2048), help="view size WxH (default 2560x2048)")
    ap.add_argument("--frames", type=int, default=10, help="frames of the orbit a mode (default 10)")
    ap.add_argument("--modes", default="points,gaussian", help="comma-separated: points, gaussian")
    ap.add_argument("--zoom", type=float, default=1.0,
                    help="camera this many times closer than ResetCamera's fit (default 1)")
    ap.add_argument("--gaussian-radius", type=float, default=0.0,
                    help="Point Gaussian radius in world units (default: the file's mean spacing)")
    ap.add_argument("--gaussian-preset", default="",
                    help="Point Gaussian shader preset (default ParaView's, 'Sphere')")
    ap.add_argument("--max-frame-s", type=float, default=60.0,
                    help="stop a mode's orbit after a frame slower than this (default 60; 0: never)")
    ap.add_argument("--no-convert", action="store_true",
                    help="draw the reader's output as it is, without ConvertToPointCloud (for a "
                         "PLY without faces 'Points' then draws nothing)")
    ap.add_argument("--out", default="out/peer", help="folder for the PNGs and JSON (default out/peer)")
    args = ap.parse_args(argv)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    for m in modes:
        if m not in MODES:
            ap.error(f"unknown mode {m!r}: expected one of {', '.join(MODES)}")
    if args.frames < 1:
        ap.error("--frames must be at least 1")
    if args.zoom <= 0.0:
        ap.error("--zoom must be positive")
    os.makedirs(args.out, exist_ok=True)

    # The machine's load as the run starts and after each mode: llvmpipe
    # draws on every core, so other work on them shows in the frame times.
    load_before = list(os.getloadavg())
    header_n, header_spacing = ply_header(args.ply)
    reader = PLYReader(FileNames=[os.path.abspath(args.ply)])
    read_s = timed(reader.UpdatePipeline)
    rss_read = peak_rss_mib()
    if args.no_convert:
        cloud, convert_s = reader, 0.0
    else:
        cloud = ConvertToPointCloud(Input=reader)
        cloud.CellGenerationMode = "Polyvertex cell"
        convert_s = timed(cloud.UpdatePipeline)
    rss_convert = peak_rss_mib()
    info = cloud.GetDataInformation()
    n_points = info.GetNumberOfPoints()
    print(f"paraview_points: read {n_points} points in {read_s:.2f} s, "
          f"converted in {convert_s:.2f} s (header says {header_n})", flush=True)

    radius, radius_source = args.gaussian_radius, "--gaussian-radius"
    if radius <= 0.0:
        radius, radius_source = default_radius(info.GetBounds(), n_points, header_spacing)

    view = CreateView("RenderView")
    view.ViewSize = list(args.size)
    view.OrientationAxesVisibility = 0
    Render(view)  # the context, for its strings
    gl = renderer_info(view)
    background = background_rgb(view, args.out)
    print(f"paraview_points: {servermanager.vtkSMProxyManager.GetParaViewSourceVersion()}; "
          f"OpenGL renderer: {gl.get('renderer', '?')}; version: {gl.get('version', '?')}", flush=True)

    common = {
        "ply": os.path.abspath(args.ply),
        "points": n_points,
        "size": list(args.size),
        "read_s": read_s,
        "convert_s": convert_s,
        "converted": not args.no_convert,
        "peak_rss_after_read_mib": rss_read,
        "peak_rss_after_convert_mib": rss_convert,
        "gaussian_radius_source": radius_source,
        "paraview": servermanager.vtkSMProxyManager.GetParaViewSourceVersion(),
        "opengl": gl,
        "view": {"use_fxaa": bool(view.UseFXAA), "depth_peeling": bool(view.DepthPeeling),
                 "orientation_axes": False},
        "lp_num_threads": os.environ.get("LP_NUM_THREADS"),
        "loadavg_before": load_before,
        "cpus": os.cpu_count(),
        "host": platform.node(),
        "timing": "Render() then glFinish() (WaitForCompletion) per frame; first frame includes "
                  "the representation's update and buffer upload; median over frames 2..K",
    }
    results = []
    for mode in modes:
        r = run_mode(mode, cloud, view, args, radius, n_points)
        r["covered_share"] = covered_share(r["image"], background)
        r.update(common)
        results.append(r)
        with open(os.path.join(args.out, f"paraview_{mode}.json"), "w") as f:
            json.dump(r, f, indent=2)
            f.write("\n")
    print(format_table(results))
    print(f"paraview_points: current RSS {current_rss_mib():.0f} MiB, peak {peak_rss_mib():.0f} MiB")


if __name__ == "__main__":
    # Returns rather than sys.exit(): pvbatch tears its views and their
    # OpenGL contexts down after the script ends, and leaving through
    # SystemExit upsets that order (GLXBadContext or a crash at exit). An
    # exception still ends pvbatch with a non-zero status.
    main(sys.argv[1:])
