"""Reads mrisph's VTK output with VTK's own readers and compares every array with the fields
that mrisph_solver_get_field gave (c_examples/vtk_output.c wrote both).

Usage: python3 vtk_check.py OUTDIR
"""
import os
import sys
import xml.etree.ElementTree as ET

from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader


def read(path):
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(path)
    reader.Update()
    if reader.GetErrorCode() != 0:
        raise SystemExit(f"VTK could not read {path}")
    return reader.GetOutput()


def main(out):
    fields = {}
    with open(os.path.join(out, "fields.txt")) as f:
        for line in f:
            name, n, *values = line.split()
            assert len(values) == int(n)
            fields[name] = [float(v) for v in values]
    n = len(fields["pressure"])

    # The .pvd index: four datasets with increasing times, each a readable .vtp.
    collection = ET.parse(os.path.join(out, "run.pvd")).getroot()
    assert collection.get("type") == "Collection"
    sets = collection.find("Collection").findall("DataSet")
    assert len(sets) == 4, f"{len(sets)} datasets in the index"
    times = [float(s.get("timestep")) for s in sets]
    assert times == sorted(times) and times[0] == 0.0 and abs(times[-1] - 3 * 3.75e-3) < 1e-12, times
    for s in sets:
        data = read(os.path.join(out, s.get("file")))
        assert data.GetNumberOfPoints() == n and data.GetNumberOfVerts() == n

    for path in [os.path.join(out, "last.vtp"), os.path.join(out, sets[-1].get("file"))]:
        data = read(path)
        points = vtk_to_numpy(data.GetPoints().GetData())
        pd = data.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        expected_names = {"velocity", "pressure", "density", "spacing", "smoothing_length", "id",
                          "kind", "free_surface"}
        assert set(arrays) == expected_names, set(arrays)
        checks = [
            ("position", points[:, :2].ravel()),
            ("velocity", arrays["velocity"][:, :2].ravel()),
            ("pressure", arrays["pressure"]),
            ("density", arrays["density"]),
            ("spacing", arrays["spacing"]),
            ("smoothing_length", arrays["smoothing_length"]),
        ]
        for name, got in checks:
            want = fields[name]
            assert len(got) == len(want), (path, name)
            worst = max(abs(a - b) for a, b in zip(got, want))
            assert worst == 0.0, f"{path}: {name} differs by {worst}"
        assert (points[:, 2] == 0).all() and (arrays["velocity"][:, 2] == 0).all()
        assert list(arrays["id"]) == list(range(n))
        # vtk_output.c writes a periodic fluid set: every particle fluid, none on a surface.
        assert (arrays["kind"] == 0).all() and (arrays["free_surface"] == 0).all()
        cells = vtk_to_numpy(data.GetVerts().GetConnectivityArray())
        assert list(cells) == list(range(n))
    print(f"VTK readers: {len(sets)} series files and last.vtp, {n} points, every array equal to get_field")


if __name__ == "__main__":
    main(sys.argv[1])
