# Run by pvbatch (tests/paraview/paraview_test.sh): opens XDMF sidecars of chute with both of
# ParaView's XDMF readers and checks what they read against the HDF5 file itself.
#   pvbatch open_snapshots.py CKPT.xmf CKPT.h5 TRAJ.xmf FRAMES
# Exit 0: every check passed; 1: a check failed (the reason is printed).
import re
import subprocess
import sys

from paraview import servermanager as sm
from paraview.simple import XDMFReader, Xdmf3ReaderS, Delete

ckpt_xmf, ckpt_h5, traj_xmf, frames = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def h5_values(path, dataset):
    text = subprocess.run(["h5dump", "-y", "-w", "0", "-m", "%.17g", "-d", dataset, path], check=True,
                          capture_output=True, text=True).stdout
    body = text[text.index("DATA {") + 6:]
    body = body[:body.index("}")]
    return [float(v) for v in re.findall(r"[-+0-9.eE]+", body)]


def open_with(reader, path):
    if reader == "xdmf3":
        return Xdmf3ReaderS(FileName=[path])
    return XDMFReader(FileNames=[path])


def first_block(data):
    # the readers give an unstructured grid, or a multiblock around one
    if data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            leaf = it.GetCurrentDataObject()
            if leaf is not None and leaf.GetNumberOfPoints() > 0:
                return leaf
            it.GoToNextItem()
        return None
    return data


radius_h5 = h5_values(ckpt_h5, "/particles/grains/radius/value")
position_h5 = h5_values(ckpt_h5, "/particles/grains/position/value")
n = len(radius_h5)
check(n > 0 and len(position_h5) == 3 * n, "h5dump reads %d radii and %d coordinates" % (n, len(position_h5)))

for reader in ("xdmf3", "legacy"):
    r = open_with(reader, ckpt_xmf)
    r.UpdatePipeline()
    g = first_block(sm.Fetch(r))
    check(g is not None, "%s reader: the checkpoint's sidecar gives a grid" % reader)
    if g is None:
        continue
    check(g.GetNumberOfPoints() == n, "%s reader: %d points (h5: %d)" % (reader, g.GetNumberOfPoints(), n))
    rad = g.GetPointData().GetArray("radius")
    check(rad is not None and rad.GetNumberOfTuples() == n, "%s reader: radius array of %d values" % (reader, n))
    if rad is not None:
        worst = max(abs(rad.GetValue(i) - radius_h5[i]) for i in range(n))
        check(worst == 0.0, "%s reader: radius equals the file's, largest difference %g" % (reader, worst))
    pts = g.GetPoints()
    worst = max(abs(pts.GetPoint(i)[k] - position_h5[3 * i + k]) for i in range(n) for k in range(3))
    check(worst == 0.0, "%s reader: positions equal the file's, largest difference %g" % (reader, worst))
    vel = g.GetPointData().GetArray("velocity")
    check(vel is not None and vel.GetNumberOfComponents() == 3, "%s reader: velocity is a 3-vector" % reader)
    Delete(r)

    t = open_with(reader, traj_xmf)
    times = list(t.TimestepValues) if t.TimestepValues is not None else []
    check(len(times) == frames, "%s reader: trajectory has %d time steps (want %d)" % (reader, len(times), frames))
    if times:
        t.UpdatePipeline(times[-1])
        g = first_block(sm.Fetch(t))
        check(g is not None and g.GetNumberOfPoints() == n,
              "%s reader: last trajectory frame has %d points" % (reader, g.GetNumberOfPoints() if g else -1))
        if g is not None:
            rad = g.GetPointData().GetArray("radius")
            check(rad is not None and rad.GetNumberOfTuples() == n, "%s reader: trajectory radius array" % reader)
    Delete(t)

if failures:
    print("%d check(s) failed" % len(failures))
    sys.exit(1)
print("all checks passed")
