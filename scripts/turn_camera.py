#!/usr/bin/env python3
"""Turns one camera of a calibration.toml on its mount: rotates it about its own centre by DEG
degrees about its image's vertical axis, as a camera knocked after calibration. For checking
the tracker's camera check (README, "Bad input").

Usage: scripts/turn_camera.py CALIBRATION.toml CAMERA_SECTION DEG   (rewrites the file)
"""
import math
import re
import sys


def rodrigues_to_matrix(r):
    theta = math.sqrt(sum(x * x for x in r))
    if theta < 1e-15:
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    k = [x / theta for x in r]
    c, s, v = math.cos(theta), math.sin(theta), 1 - math.cos(theta)
    return [[c + k[0] * k[0] * v, k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s],
            [k[1] * k[0] * v + k[2] * s, c + k[1] * k[1] * v, k[1] * k[2] * v - k[0] * s],
            [k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s, c + k[2] * k[2] * v]]


def matrix_to_rodrigues(m):
    cos_theta = max(-1.0, min(1.0, (m[0][0] + m[1][1] + m[2][2] - 1) / 2))
    theta = math.acos(cos_theta)
    if theta < 1e-12:
        return [0.0, 0.0, 0.0]
    axis = [m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]]
    norm = math.sqrt(sum(x * x for x in axis))
    if norm < 1e-9:
        raise SystemExit("turn_camera: rotation near 180 degrees is not handled")
    return [theta * x / norm for x in axis]


def multiply(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def main():
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    path, camera, degrees = sys.argv[1], sys.argv[2], float(sys.argv[3])
    text = open(path).read()
    start = text.find("[%s]" % camera)
    if start < 0:
        raise SystemExit("turn_camera: %s has no section [%s]" % (path, camera))
    a = math.radians(degrees)
    turn = [[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]]

    def vector(key):
        match = re.compile(key + r" = \[([^\]]*)\]").search(text, start)
        if match is None:
            raise SystemExit("turn_camera: [%s] has no %s" % (camera, key))
        return match, [float(x) for x in match.group(1).split(",")]

    match, rotation = vector("rotation")
    turned = matrix_to_rodrigues(multiply(turn, rodrigues_to_matrix(rotation)))
    text = text[:match.start()] + "rotation = [ %r, %r, %r]" % tuple(turned) + text[match.end():]
    match, translation = vector("translation")
    moved = [sum(turn[i][k] * translation[k] for k in range(3)) for i in range(3)]
    text = text[:match.start()] + "translation = [ %r, %r, %r]" % tuple(moved) + text[match.end():]
    with open(path, "w") as out:
        out.write(text)


if __name__ == "__main__":
    main()
