# pvbatch render_snapshot.py GRAINS.xmf OUT.png [legacy|xdmf3]
# Renders the grains of a chute sidecar (its last time step) offscreen as spheres of their
# own size: Point Gaussian representation scaled by the radius array, coloured by |v|.
import sys

from paraview.simple import (XDMFReader, Xdmf3ReaderS, Show, GetActiveViewOrCreate, ColorBy,
                             GetColorTransferFunction, GetScalarBar, SaveScreenshot, Render)

path, out = sys.argv[1], sys.argv[2]
kind = sys.argv[3] if len(sys.argv) > 3 else "legacy"
reader = Xdmf3ReaderS(FileName=[path]) if kind == "xdmf3" else XDMFReader(FileNames=[path])
times = list(reader.TimestepValues) if reader.TimestepValues else []
view = GetActiveViewOrCreate("RenderView")
if times:
    view.ViewTime = times[-1]
view.ViewSize = [1400, 700]
view.Background = [1, 1, 1]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.OrientationAxesVisibility = 1
rep = Show(reader, view)
rep.SetRepresentationType("Point Gaussian")
rep.ShaderPreset = "Sphere"
rep.ScaleByArray = 1
rep.SetScaleArray = ["POINTS", "radius"]
rep.UseScaleFunction = 0   # the radius array is the sphere's radius, as it is
rep.GaussianRadius = 1.0
ColorBy(rep, ("POINTS", "velocity", "Magnitude"))
lut = GetColorTransferFunction("velocity")
lut.ApplyPreset("Viridis (matplotlib)", True)
rep.SetScalarBarVisibility(view, True)
bar = GetScalarBar(lut, view)
bar.Title = "|v| [sqrt(gd)]"
bar.ComponentTitle = ""
bar.TitleColor = [0, 0, 0]
bar.LabelColor = [0, 0, 0]
# from the side wall at y < 0, a little above: x (downstream) to the right, z up
cam = view.GetActiveCamera()
cam.SetFocalPoint(0, 0, 0)
cam.SetPosition(0, -1, 0.35)
cam.SetViewUp(0, 0, 1)
view.ResetCamera()
cam.Dolly(1.4)
Render(view)
SaveScreenshot(out, view, ImageResolution=[1400, 700])
print("wrote", out)
