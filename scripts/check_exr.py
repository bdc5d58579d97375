#!/usr/bin/env python3
"""Reads gemfire EXR frames with the reference OpenEXR library (an independent reader)
and checks their channels, size, chromaticities, provenance attributes and values.

usage: check_exr.py WIDTH HEIGHT FRAME.exr [FRAME.exr ...]
"""
import sys

import numpy as np
import OpenEXR


def check(path, width, height):
    f = OpenEXR.File(path)
    header = f.header()
    names = sorted(c.name for c in header["channels"])
    assert names == ["A", "B", "G", "R", "Z", "gemfire.rays", "gemfire.splits", "id"], names
    for key in ["gemfire.sequence", "gemfire.frame", "gemfire.settingsHash", "gemfire.spp",
                "gemfire.wavelengths", "gemfire.wavelengthMode", "gemfire.seed",
                "gemfire.version", "software", "framesPerSecond"]:
        assert key in header, f"{key} missing from {sorted(header)}"
    assert str(header["software"]).startswith("gemfire "), header["software"]
    (x0, y0), (x1, y1) = header["dataWindow"]
    assert (x1 - x0 + 1, y1 - y0 + 1) == (width, height), header["dataWindow"]
    chroma = header["chromaticities"]
    assert abs(chroma[0] - 0.64) < 1e-6 and abs(chroma[6] - 0.3127) < 1e-6, chroma
    channels = f.channels()
    rgba = channels["RGBA"].pixels
    splits = channels["gemfire.splits"].pixels
    rays = channels["gemfire.rays"].pixels
    depth = channels["Z"].pixels
    ids = channels["id"].pixels
    assert (rays >= 1).all(), "every sample casts its camera ray"
    assert np.isfinite(depth).all() and (depth >= 0).all(), "Z is finite, 0 for no hit"
    assert np.isfinite(ids).all() and (ids >= 0).all() and (ids == np.round(ids)).all()
    assert ((depth > 0) == (rgba[..., 3] > 0)).all(), "Z where a sample hit"
    assert rgba.shape == (height, width, 4) and rgba.dtype == np.float32, rgba.shape
    assert np.isfinite(rgba).all() and np.isfinite(splits).all()
    assert (rgba[..., 3] >= 0).all() and (rgba[..., 3] <= 1).all()
    return float(rgba[..., :3].mean()), float(splits.mean())


def main():
    width, height = int(sys.argv[1]), int(sys.argv[2])
    for path in sys.argv[3:]:
        mean, splits = check(path, width, height)
        print(f"{path}: OK (OpenEXR {OpenEXR.__version__}), mean RGB {mean:.4f}, mean splits {splits:.3f}")


if __name__ == "__main__":
    main()
