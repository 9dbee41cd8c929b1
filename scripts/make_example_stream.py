"""Write the built-in example stream ``src/victimfusion/examples/arena.jsonl``.

A robot drives 6 m along a corridor (x axis) at 0.4 m/s with an RGB-D camera
and a thermal camera looking to its left (+y). Beside the corridor:

* a victim at (2.0, 1.5, 0.4): face, heat, motion;
* a heated hole at (2.45, 1.55, 0.4) sharing the victim's heat blob (Figure 4.18);
* a QR sheet with two codes at (4.0, 1.6, 0.8) (test 6.1);
* a lone hole at (5.0, 1.5, 0.2);
* false faces on the wood grain at (3.2, 1.7, 1.0), found in 30 % of frames (Figure 6.4);
* random false faces and heat blobs (clutter).

At the end the operator verifies the victim (4.6). Detection rates, noise and
P_seen/P_unseen are of the order of the thesis' Tables 6.1/6.2. Run
``python scripts/make_example_stream.py`` to regenerate it (seeded).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parents[1] / "src/victimfusion/examples/arena.jsonl"
RNG = np.random.default_rng(2014)

# name: (feature_type, true position, radius, detection prob, sigma, text)
TRUE = [
    ("face", (2.0, 1.5, 0.45), 0.08, 0.9, 0.01, None),
    ("heat", (2.2, 1.55, 0.4), 0.25, 0.95, 0.02, None),
    ("motion", (2.0, 1.5, 0.4), 0.2, 0.5, 0.03, None),
    ("hole", (2.5, 1.6, 0.4), 0.12, 0.85, 0.01, None),
    ("qr", (4.0, 1.6, 0.85), 0.05, 0.6, 0.005, "ARENA-SHEET-7 big"),
    ("qr", (4.1, 1.6, 0.75), 0.03, 0.85, 0.005, "ARENA-SHEET-7 small"),
    ("hole", (5.0, 1.5, 0.2), 0.15, 0.8, 0.01, None),
    ("face", (3.2, 1.7, 1.0), 0.1, 0.3, 0.01, None),  # wood grain
]
SENSORS = {
    # feature_type: (detector, rate Hz, p_seen, p_unseen, h_fov, v_fov, max_range, sensor frame)
    "face": ("kinect_face", 10.0, 0.7, 0.4, 58.0, 45.0, 4.0, "kinect"),
    "hole": ("kinect_hole", 10.0, 0.7, 0.4, 58.0, 45.0, 4.0, "kinect"),
    "motion": ("kinect_motion", 10.0, 0.6, 0.45, 58.0, 45.0, 4.0, "kinect"),
    "qr": ("kinect_qr", 10.0, 0.8, 0.3, 58.0, 45.0, 3.0, "kinect"),
    "heat": ("thermal_heat", 20.0, 0.7, 0.4, 48.0, 36.0, 6.0, "thermal"),
}
CLUTTER = {"face": 0.05, "heat": 0.05}  # false features per frame
SPEED, DURATION = 0.4, 15.0
LEFT = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))  # yaw +90 degrees


def in_view(sensor_xy, point, h_fov, v_fov, max_range, height):
    dx, dy, dz = point[0] - sensor_xy[0], point[1] - sensor_xy[1], point[2] - height
    forward, left = dy, -dx  # the sensor looks along +y
    return (
        0.3 < forward <= max_range
        and abs(math.atan2(left, forward)) <= math.radians(h_fov / 2)
        and abs(math.atan2(dz, forward)) <= math.radians(v_fov / 2)
    )


def main() -> None:
    lines = []
    for ftype, (det, rate, ps, pu, hf, vf, rng_max, frame) in SENSORS.items():
        for k in range(int(DURATION * rate)):
            stamp = round(k / rate, 4)
            x = min(SPEED * stamp, 6.0) - 0.5
            height = 0.5
            feats = []
            for t, pos, r, p, sigma, text in TRUE:
                if t != ftype or not in_view((x, 0.0), pos, hf, vf, rng_max, height):
                    continue
                if RNG.random() < p:
                    noisy = np.asarray(pos) + RNG.normal(0, sigma, 3)
                    feats.append(
                        {
                            "position": [round(float(c), 4) for c in noisy],
                            "radius": round(float(abs(r + RNG.normal(0, sigma / 2))), 4),
                            "text": text,
                        }
                    )
            if RNG.random() < CLUTTER.get(ftype, 0.0):
                pos = [x + RNG.uniform(-1, 1), RNG.uniform(1, 3), RNG.uniform(0, 1.5)]
                feats.append({"position": [round(c, 4) for c in pos], "radius": 0.1, "text": None})
            lines.append(
                (
                    stamp,
                    {
                        "stamp": stamp,
                        "detector": det,
                        "feature_type": ftype,
                        "sensor": {
                            "frame": frame,
                            "position": [round(x, 4), 0.0, height],
                            "orientation": [round(c, 6) for c in LEFT],
                            "fov": {
                                "kind": "frustum",
                                "h_fov_deg": hf,
                                "v_fov_deg": vf,
                                "min_range": 0.3,
                                "max_range": rng_max,
                            },
                        },
                        "p_seen": ps,
                        "p_unseen": pu,
                        "features": feats,
                    },
                )
            )
    lines.append(
        (
            DURATION,
            {
                "stamp": DURATION,
                "verification": {
                    "action": "add",
                    "type": "verified_victim",
                    "position": [2.0, 1.5, 0.45],
                    "radius": 0.3,
                },
            },
        )
    )
    lines.sort(key=lambda item: item[0])
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text("".join(json.dumps(m) + "\n" for _, m in lines), encoding="utf-8")
    print(f"{len(lines)} messages -> {OUT}")


if __name__ == "__main__":
    main()
