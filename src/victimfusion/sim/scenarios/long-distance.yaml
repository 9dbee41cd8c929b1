# Thesis 6.2 "Long Distance Test" (Figure 6.2).
#
# The robot and its sensor head do not move; it sees five objects farther
# away than in 6.1: a victim sitting on the floor (baby doll and heating
# pad), a hole with a heating pad, a simple hole, a QR code sheet facing the
# camera and one perpendicular to the viewing direction. "The Kinect runs for
# 279 turns and the thermal camera runs for 580 turns": 93 s at 3 Hz and
# 6.2365 Hz.
#
# Detector statistics: Table 6.5 (face 76/279 = 0.2724 and no false face;
# heat never missed; hole 557/558 = 0.9982 with 1 false hole in 279 frames;
# QR big 29/279 = 0.104; the sideways code and the small codes never found)
# and Table 6.6 (sigma per detector). Each sheet carries a big and a small
# code: Table 6.5 counts 558 small-code positives in 279 frames, and Table
# 6.8 four QR tracks.
#
# The victim's heat feature is offset 0.15 m behind the doll and 0.1 m down:
# "the heat detector uses raycasting to project the position of the heat
# source on the ground behind the doll" (the largest error of Table 6.7).
name: long-distance
description: "Thesis 6.2: standing robot, five objects at 2.5-3.5 m"
seed: 62
duration: 93.0

map:
  resolution: 0.05
  bounds: [-1.0, -2.5, 4.5, 2.5]
  walls:
    - {start: [-0.9, -2.4], end: [4.4, -2.4]}
    - {start: [4.4, -2.4], end: [4.4, 2.4]}
    - {start: [4.4, 2.4], end: [-0.9, 2.4]}
    - {start: [-0.9, 2.4], end: [-0.9, -2.4]}

feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}
  hole: {type: hole, label: Hole}
  qr_big: {type: qr, label: QR Code (big)}
  qr_side: {type: qr, label: QR Code (side)}
  qr_small: {type: qr, label: QR Code (small)}

object_types:
  sitting_victim:
    type: victim
    features:
      # Table 6.5 face: 76 / 279 = 0.2724.  Table 6.6 face sigma.
      - {feature: face, probability: 0.2724, radius: 0.07, offset: [0.0, 0.0, 0.05],
         sigma: [0.0071628, 0.0025864, 0.0031929], radius_sigma: 0.00054819,
         size_m: 0.12, size_sigma: 0.015}
      # Table 6.5 heat: never missed.  Table 6.6 heat sigma.
      - {feature: heat, probability: 1.0, radius: 0.10, offset: [0.15, 0.0, -0.10],
         sigma: [0.0036037, 0.0037221, 0.0038086], radius_sigma: 0.0016632,
         temperature_c: 37.0, temperature_sigma: 1.0}
  heated_hole:
    type: heated_hole
    features:
      # Table 6.5 hole: 557 / 558 = 0.9982.  Table 6.6 hole sigma.
      - {feature: hole, probability: 0.9982, radius: 0.12,
         sigma: [0.0106716, 0.0070939, 0.0054066], radius_sigma: 0.0046165}
      - {feature: heat, probability: 1.0, radius: 0.10, offset: [0.03, 0.0, 0.0],
         sigma: [0.0036037, 0.0037221, 0.0038086], radius_sigma: 0.0016632,
         temperature_c: 40.0, temperature_sigma: 1.0}
  hole:
    type: hole
    features:
      - {feature: hole, probability: 0.9982, radius: 0.12,
         sigma: [0.0106716, 0.0070939, 0.0054066], radius_sigma: 0.0046165}
  qr_sheet_facing:
    type: qr_code
    features:
      # Table 6.5 QR Code (big): 29 / 279 = 0.104.  Table 6.6 QR sigma.
      - {feature: qr_big, probability: 0.104, radius: 0.06, offset: [0.0, 0.07, 0.0],
         sigma: [0.0175356, 0.0044963, 0.0055691], radius_sigma: 0.00095211}
      # Table 6.5 QR Code (small): 0 / 558.
      - {feature: qr_small, probability: 0.0, radius: 0.03, offset: [0.0, -0.07, 0.0],
         sigma: [0.0175356, 0.0044963, 0.0055691], radius_sigma: 0.00095211}
  qr_sheet_side:
    type: qr_code
    features:
      # Table 6.5 QR Code (side): 0 / 279.
      - {feature: qr_side, probability: 0.0, radius: 0.06, offset: [0.07, 0.0, 0.0],
         sigma: [0.0175356, 0.0044963, 0.0055691], radius_sigma: 0.00095211}
      - {feature: qr_small, probability: 0.0, radius: 0.03, offset: [-0.07, 0.0, 0.0],
         sigma: [0.0175356, 0.0044963, 0.0055691], radius_sigma: 0.00095211}

objects:
  - {name: Person 1, type: sitting_victim, position: [3.0, 0.9, 0.20]}
  - {name: Heated Hole 1, type: heated_hole, position: [3.4, 0.1, 0.35]}
  - {name: Hole 1, type: hole, position: [3.4, -0.6, 0.35]}
  - {name: QR Code Sheet 1, type: qr_sheet_facing, position: [3.3, -1.3, 0.50]}
  - {name: QR Code Sheet 2, type: qr_sheet_side, position: [2.6, -1.25, 0.50]}

false_features:
  clutter:
    # Table 6.5 hole: FP 1 in 279 frames.
    - {feature: hole, rate: 0.00358, radius: 0.1, radius_sigma: 0.03, z_range: [0.1, 0.8]}

robots:
  - name: robot
    position: [0.0, 0.0]
    yaw_deg: 0.0
    radius: 0.3
    sensors:
      - name: kinect
        rate_hz: 3.0
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        min_range: 0.5
        height: 0.5
        p_seen: 0.7
        p_unseen: 0.4
        p_unseen_by: {face: 0.45, qr: 0.48}
        p_seen_by: {qr: 0.9}
        detectors: [face, hole, qr]
      - name: thermal
        rate_hz: 6.2365
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        height: 0.5
        p_seen: 0.7
        p_unseen: 0.4
        detectors: [heat]

# The 3D arena of the sensor-level run (`victimfusion run long-distance --sensor-level`):
# the five objects at 2.5-3.5 m. The holes are in the front wall of a box at
# x = 3.5; the second QR sheet stands perpendicular to the view.
arena:
  walls_from_map: 1.2
  walls:
    - start: [3.5, -1.6]
      end: [3.5, 0.6]
      height: 0.8
      openings:
        - {name: Hole 1, at: 1.0, z: 0.35, width: 0.26}
        - {name: Heated Hole 1, at: 1.7, z: 0.35, width: 0.26, heat_c: 40.0}
  victims:
    - {name: Person 1, kind: doll, position: [3.0, 0.9, 0.25], yaw_deg: 180, body_c: 38.0,
       skin_c: 34.0}
  qr_sheets:
    - name: QR Code Sheet 1
      position: [3.49, -1.3, 0.5]
      yaw_deg: 180
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
    - name: QR Code Sheet 2
      position: [2.6, -1.25, 0.5]
      yaw_deg: 90
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_side},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
