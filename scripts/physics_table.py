#!/usr/bin/env python3
"""The physics prior's on/off table for scripts/physics_benchmark.sh.

Per sequence and mode: MPJPE, jitter and foot skate as excess over the ground truth's own
(mocap eval), contact accuracy, the ground truth's flight phases (runs of >= 5 frames without a
foot down: the walk's gaps of up to 3 frames at toe-off are the floor test's, walking has no
flight; the hop's lasts 10 frames) found by the track (some frame of the run with no foot
contact), and how many of the runs' frames it finds, and solve time per
frame (summary.json). Usage: physics_table.py BENCHMARK_DIR SEQUENCE...
"""
import json
import os
import sys


def load(path):
    with open(path) as file:
        return json.load(file)


def flights(sequence, track):
    truth = load(os.path.join(sequence, "groundtruth", "joints.json"))
    none = [not any(frame.get("contacts", {}).values()) for frame in truth["frames"]]
    frames = [frame["frame"] for frame in truth["frames"]]
    runs, begin = [], None
    for i, flag in enumerate(none + [False]):
        if flag and begin is None:
            begin = i
        if not flag and begin is not None:
            if i - begin >= 5:
                runs.append(frames[begin:i])
            begin = None
    found = found_frames = 0
    for run in runs:
        in_run = 0
        for frame in run:
            path = os.path.join(track, "poses", "%06d.json" % frame)
            if not os.path.exists(path):
                continue
            contacts = load(path).get("contacts")
            if contacts is not None and not contacts.get("LeftFoot", True) and not contacts.get("RightFoot", True):
                in_run += 1
        found += in_run > 0
        found_frames += in_run
    return found, len(runs), found_frames, sum(len(run) for run in runs)


def main():
    directory, sequences = sys.argv[1], sys.argv[2:]
    header = "%-30s %4s %8s %12s %12s %9s %14s %9s %8s" % (
        "sequence", "mode", "MPJPE", "jitter_exc", "skate_exc", "contacts", "flights", "solve_ms", "total_s")
    print(header)
    rows = {}
    for name in sequences:
        sequence = os.path.join(directory, name)
        for mode in ("off", "on"):
            track = sequence + "_physics_" + mode
            try:
                report = load(os.path.join(track, "eval.json"))
                summary = load(os.path.join(track, "summary.json"))
            except (OSError, ValueError) as error:
                print("%-30s %4s  missing (%s)" % (name, mode, error))
                continue
            jitter = report["jitter_m_per_s3"]["track"] - report["jitter_m_per_s3"]["groundtruth"]
            skate = report["foot_skate_mm_per_frame"]["track"] - report["foot_skate_mm_per_frame"]["groundtruth"]
            accuracy = report.get("contact_accuracy")
            found, total, found_frames, total_frames = flights(sequence, track)
            solve = summary["timings_ms_per_frame"]["solve"]
            rows[(name, mode)] = (report["mpjpe_mm"], jitter, skate, solve, summary["seconds"])
            print("%-30s %4s %8.1f %12.1f %12.2f %9s %14s %9.0f %8.0f" % (
                name, mode, report["mpjpe_mm"], jitter, skate,
                "-" if accuracy is None else "%.1f%%" % (100 * accuracy),
                "%d/%d (%d/%d fr)" % (found, total, found_frames, total_frames) if mode == "on" else "-", solve,
                summary["seconds"]))
        if (name, "off") in rows and (name, "on") in rows:
            off, on = rows[(name, "off")], rows[(name, "on")]
            def reduction(a, b):
                return "%+.0f%%" % (100 * (b / a - 1)) if a > 0 else "n/a"
            print("%-30s %4s %+8.1f %12s %12s %9s %14s %9s %8s" % (
                "", "diff", on[0] - off[0], reduction(off[1], on[1]), reduction(off[2], on[2]), "", "",
                reduction(off[3], on[3]), reduction(off[4], on[4])))
    print("(MPJPE mm; jitter_exc m/s^3 and skate_exc mm/frame: track minus ground truth; diff rows: on minus off,"
          " excess and time as relative change)")


if __name__ == "__main__":
    main()
