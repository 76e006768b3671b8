"""Each named scenario's run summary and a SHA-256 of its trajectory (t, q, v, tau), as JSON.

Used to check that a change moves no number: run it before and after, then compare.

Usage::

    python scripts/run-summaries.py OUT.json SCENARIO [SCENARIO ...]
"""

import hashlib
import json
import sys

import numpy as np

import uneven

out = {}
names = sys.argv[2:]
for name in names:
    r = uneven.run(name, raise_on_failure=False)
    tr = r.trajectory
    h = hashlib.sha256()
    for a in (tr.t, tr.q, tr.v, tr.tau):
        h.update(np.ascontiguousarray(a).tobytes())
    out[name] = {"summary": json.loads(json.dumps(r.summary, default=str)), "traj_sha": h.hexdigest()}
json.dump(out, open(sys.argv[1], "w"), indent=1, sort_keys=True)
