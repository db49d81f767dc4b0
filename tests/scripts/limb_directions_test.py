#!/usr/bin/env python3
"""scripts/limb_directions.py on a made-up track: the left forearm turned by 90 degrees, the
right hand by 30, everything else as the truth; the script must print those angles."""
import json
import math
import os
import subprocess
import sys
import tempfile

script = sys.argv[1]
names = ['LeftArm', 'LeftForeArm', 'LeftHand', 'LeftFingerBase', 'LThumb',
         'RightArm', 'RightForeArm', 'RightHand', 'RightFingerBase', 'RThumb']
truth = {'LeftArm': [0.2, 1.4, 0], 'LeftForeArm': [0.2, 1.1, 0], 'LeftHand': [0.2, 0.85, 0],
         'LeftFingerBase': [0.2, 0.75, 0], 'LThumb': [0.25, 0.8, 0],
         'RightArm': [-0.2, 1.4, 0], 'RightForeArm': [-0.2, 1.1, 0], 'RightHand': [-0.2, 0.85, 0],
         'RightFingerBase': [-0.2, 0.75, 0], 'RThumb': [-0.25, 0.8, 0]}
track = {k: list(v) for k, v in truth.items()}
# The left forearm points forward instead of down (90 degrees); its hand goes with it, turned
# the same way so the hand's own segments keep their angle to the forearm.
track['LeftHand'] = [0.2, 1.1, 0.25]
track['LeftFingerBase'] = [0.2, 1.1, 0.35]
track['LThumb'] = [0.25, 1.1, 0.3]
# The right hand's finger base turned by 30 degrees about the wrist.
t = math.radians(30)
track['RightFingerBase'] = [-0.2, 0.85 - 0.1 * math.cos(t), 0.1 * math.sin(t)]
with tempfile.TemporaryDirectory() as folder:
    os.makedirs(os.path.join(folder, 'seq', 'groundtruth'))
    os.makedirs(os.path.join(folder, 'track', 'poses'))
    json.dump({'joint_names': names, 'frames': [{'joints': [truth[n] for n in names]}] * 2},
              open(os.path.join(folder, 'seq', 'groundtruth', 'joints.json'), 'w'))
    for frame in range(2):
        json.dump({'joints': track}, open(os.path.join(folder, 'track', 'poses', '%06d.json' % frame), 'w'))
    out = subprocess.run([sys.executable, script, os.path.join(folder, 'track'), os.path.join(folder, 'seq')],
                         capture_output=True, text=True, check=True).stdout
print(out)
rows = {line[:28].strip(): float(line[28:].split()[0]) for line in out.splitlines()}
expected = {'Left upper arm': 0, 'Left forearm': 90, 'Left hand to finger base': 90, 'Right forearm': 0,
            'Right hand to finger base': 30, 'Right hand to thumb': 0}
failed = [k for k, v in expected.items() if abs(rows.get(k, -1e9) - v) > 0.05]
if failed:
    sys.exit('wrong angles for: ' + ', '.join(failed))
