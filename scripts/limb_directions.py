#!/usr/bin/env python3
"""Mean angle (degrees) between a track's and the truth's direction of each arm segment.

Usage: scripts/limb_directions.py TRACK SEQUENCE

TRACK is a `mocap track` output folder (poses/<frame>.json), SEQUENCE the rendered sequence
with groundtruth/joints.json. For each side it prints the upper arm (shoulder to elbow), the
forearm (elbow to wrist) and the hand (wrist to finger base, wrist to thumb): how far the track
turned each segment away from the truth, averaged over the frames both have.
"""
import json
import math
import os
import sys


def direction(a, b):
    v = [b[i] - a[i] for i in range(3)]
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v] if n > 0 else None


def angle_deg(u, v):
    return math.degrees(math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(u, v))))))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    track, sequence = sys.argv[1], sys.argv[2]
    truth_file = os.path.join(sequence, 'groundtruth', 'joints.json')
    try:
        truth = json.load(open(truth_file))
    except (OSError, ValueError) as error:
        sys.exit('%s: %s' % (truth_file, error))
    segments = []
    for side, thumb in (('Left', 'LThumb'), ('Right', 'RThumb')):
        segments += [(side + ' upper arm', side + 'Arm', side + 'ForeArm'),
                     (side + ' forearm', side + 'ForeArm', side + 'Hand'),
                     (side + ' hand to finger base', side + 'Hand', side + 'FingerBase'),
                     (side + ' hand to thumb', side + 'Hand', thumb)]
    sums, counts = {}, {}
    for index, frame in enumerate(truth['frames']):
        path = os.path.join(track, 'poses', '%06d.json' % index)
        if not os.path.exists(path):
            continue
        tracked = json.load(open(path)).get('joints', {})
        true_joints = dict(zip(truth['joint_names'], frame['joints']))
        for name, a, b in segments:
            if a not in tracked or b not in tracked:
                continue
            u, v = direction(true_joints[a], true_joints[b]), direction(tracked[a], tracked[b])
            if u is None or v is None:
                continue
            sums[name] = sums.get(name, 0.0) + angle_deg(u, v)
            counts[name] = counts.get(name, 0) + 1
    if not counts:
        sys.exit('%s: no frame has both a pose and the truth' % track)
    for name, _, _ in segments:
        if name in counts:
            print('%-28s %6.1f deg over %d frames' % (name, sums[name] / counts[name], counts[name]))


if __name__ == '__main__':
    main()
