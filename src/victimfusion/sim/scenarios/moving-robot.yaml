# Thesis 6.3 "Moving Robot Test" (Figure 6.3).
#
# "The robot drives from one location to another and then observes the
# objects from the new location for a few seconds." The arena holds the five
# objects of 6.2 (west room, seen from the start as in 6.2) and more: 2 QR
# code sheets (the thesis: 2 QR codes; Table 6.12 lists five sheets), 1 more
# victim, 1 face (a baby doll without heating pad) and 2 holes, plus the
# "last victim" the system missed and a hole beyond the two extra ones so
# that the object counts of Table 6.14 (3 persons, 4 holes, 5 QR sheets)
# exist. The Kinect ran for 533 turns and the thermal camera for 1899: 3 Hz
# and 10.7 Hz over the ~175 s path.
#
# Detector statistics (Table 6.10, Table 6.11):
# * face: P_TP 0.6164 over all faces, 59 false faces, "not detected at random
#   positions, but repeatedly at the same ones" (Figure 6.4: an eye chart, a
#   face in the wood grain): four persistent false faces and a little clutter.
#   The last victim's face is never found (the shadow of the hole, 6.3).
# * heat: P_TP 0.6367; the last heating pad "automatically switched off after
#   30 min" (probability 0); one heating pad seen through a hole in a wall is
#   projected onto the wall (Figure 4.5(a)): a persistent false heat feature.
# * hole: P_TP 0.5896 and 47 false holes: two holes seen at a grazing angle
#   (Table 6.15: 0.01 at 45 degrees) are rarely found, three dark places are
#   found again and again, and some random clutter.
# * QR: big codes 0.6854, small codes never, no false QR code.
# Sigma per detector from Table 6.11.
name: moving-robot
description: "Thesis 6.3: the robot explores an arena of two rooms and stops to look"
seed: 63

map:
  resolution: 0.05
  bounds: [0.0, 0.0, 8.0, 6.0]
  walls:
    - {start: [0.0, 0.0], end: [8.0, 0.0]}
    - {start: [8.0, 0.0], end: [8.0, 6.0]}
    - {start: [8.0, 6.0], end: [0.0, 6.0]}
    - {start: [0.0, 6.0], end: [0.0, 0.0]}
    # Wall A divides the west and the east room; the rooms connect north of it.
    - {start: [4.0, 0.0], end: [4.0, 3.6]}
    # Wall B: a short wall in the west room.
    - {start: [0.0, 4.0], end: [2.2, 4.0]}

feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}
  hole: {type: hole, label: Hole}
  qr_big: {type: qr, label: QR Code (big)}
  qr_small: {type: qr, label: QR Code (small)}

object_types:
  sitting_victim:
    type: victim
    features:
      - {feature: face, probability: 0.8, radius: 0.07, offset: [0.0, 0.0, 0.05],
         sigma: [0.066356, 0.044867, 0.032872], radius_sigma: 0.0029309,
         size_m: 0.12, size_sigma: 0.015}
      # Heat projected on the ground behind the doll, as in 6.2.
      - {feature: heat, probability: 0.85, radius: 0.10, offset: [0.15, 0.0, -0.10],
         sigma: [0.047901, 0.021553, 0.024331], radius_sigma: 0.028772,
         temperature_c: 37.0, temperature_sigma: 1.0}
  victim_in_hole:
    type: victim
    features:
      - {feature: face, probability: 0.8, radius: 0.07, offset: [0.0, 0.0, 0.04],
         sigma: [0.066356, 0.044867, 0.032872], radius_sigma: 0.0029309,
         size_m: 0.12, size_sigma: 0.015}
      - {feature: heat, probability: 0.85, radius: 0.10,
         sigma: [0.047901, 0.021553, 0.024331], radius_sigma: 0.028772,
         temperature_c: 37.0, temperature_sigma: 1.0}
      - {feature: hole, probability: 0.7, radius: 0.12,
         sigma: [0.021715, 0.021705, 0.028039], radius_sigma: 0.0058677}
  doll:
    type: face
    features:
      - {feature: face, probability: 0.8, radius: 0.07,
         sigma: [0.066356, 0.044867, 0.032872], radius_sigma: 0.0029309,
         size_m: 0.12, size_sigma: 0.015}
  heated_hole:
    type: heated_hole
    features:
      - {feature: hole, probability: 0.7, radius: 0.12,
         sigma: [0.021715, 0.021705, 0.028039], radius_sigma: 0.0058677}
      - {feature: heat, probability: 0.85, radius: 0.10, offset: [0.03, 0.0, 0.0],
         sigma: [0.047901, 0.021553, 0.024331], radius_sigma: 0.028772,
         temperature_c: 40.0, temperature_sigma: 1.0}
  hole:
    type: hole
    features:
      - {feature: hole, probability: 0.7, radius: 0.12,
         sigma: [0.021715, 0.021705, 0.028039], radius_sigma: 0.0058677}
  qr_sheet:
    type: qr_code
    features:
      # Table 6.10 QR Code (big): 220 / 321 = 0.6854.
      - {feature: qr_big, probability: 0.6854, radius: 0.06, offset: [0.0, 0.07, 0.0],
         sigma: [0.029344, 0.019791, 0.014583], radius_sigma: 0.0023371}
      # "The QR code detector did never detect the small features" (6.3).
      - {feature: qr_small, probability: 0.0, radius: 0.03, offset: [0.0, -0.07, 0.0],
         sigma: [0.029344, 0.019791, 0.014583], radius_sigma: 0.0023371}

objects:
  # West room: the objects of 6.2.
  - {name: Person 1, type: sitting_victim, position: [3.7, 2.2, 0.20]}
  - {name: Heated Hole 1, type: heated_hole, position: [3.88, 1.2, 0.35]}
  - {name: Hole 1, type: hole, position: [3.88, 0.5, 0.35]}
  - {name: QR Code Sheet 1, type: qr_sheet, position: [3.9, 2.9, 0.50]}
  - {name: QR Code Sheet 2, type: qr_sheet, position: [1.5, 3.9, 0.60], yaw_deg: 90}
  # East room.
  - {name: Person 2, type: victim_in_hole, position: [7.88, 1.0, 0.40]}
  # The last victim: heating pad off, face in the shadow of the hole (6.3).
  - name: Person 3
    type: victim_in_hole
    position: [7.88, 2.8, 0.40]
    probability: {face: 0.0, heat: 0.0, hole: 0.0}
  - {name: Face 1, type: doll, position: [5.5, 0.12, 0.30]}
  - {name: Hole 2, type: hole, position: [7.88, 4.5, 0.30]}
  # Seen only at a grazing angle (Table 6.15) and missed.
  - {name: Hole 3, type: hole, position: [5.5, 5.88, 0.30], probability: {hole: 0.05}}
  - {name: Hole 4, type: hole, position: [4.12, 1.8, 0.30], probability: {hole: 0.05}}
  - {name: QR Code Sheet 3, type: qr_sheet, position: [5.0, 5.9, 0.60], yaw_deg: 90}
  - {name: QR Code Sheet 4, type: qr_sheet, position: [7.9, 5.0, 0.60]}
  - {name: QR Code Sheet 5, type: qr_sheet, position: [6.0, 0.1, 0.60], yaw_deg: 90}

false_features:
  persistent:
    # Figure 6.4(a): an eye chart detected as a face.
    - {name: eye chart, feature: face, position: [0.1, 3.0, 0.9], probability: 0.45,
       radius: 0.08, sigma: [0.03, 0.03, 0.03], radius_sigma: 0.003,
       size_m: 0.04, size_sigma: 0.01}
    # Figure 6.4(b): faces in the wood grain (size_m: what the face detector's box
    # and the depth make of them; not all of them the wrong size).
    - {name: wood grain 1, feature: face, position: [4.1, 2.6, 0.5], probability: 0.35,
       radius: 0.07, sigma: [0.03, 0.03, 0.03], radius_sigma: 0.003,
       size_m: 0.30, size_sigma: 0.05}
    - {name: wood grain 2, feature: face, position: [7.9, 3.6, 0.7], probability: 0.35,
       radius: 0.07, sigma: [0.03, 0.03, 0.03], radius_sigma: 0.003,
       size_m: 0.09, size_sigma: 0.02}
    - {name: wood grain 3, feature: face, position: [3.9, 0.2, 0.6], probability: 0.35,
       radius: 0.07, sigma: [0.03, 0.03, 0.03], radius_sigma: 0.003,
       size_m: 0.25, size_sigma: 0.05}
    # A heating pad seen through a hole, projected onto the wall (Figure 4.5(a));
    # cooler than the pad, as warm as a body.
    - {name: heat on wall, feature: heat, position: [4.06, 3.2, 0.6], probability: 0.6,
       radius: 0.15, sigma: [0.02, 0.05, 0.03], radius_sigma: 0.03,
       temperature_c: 33.0, temperature_sigma: 2.0}
    # Dark places the hole detector takes for holes.
    - {name: dark corner, feature: hole, position: [0.1, 2.0, 0.2], probability: 0.5,
       radius: 0.12, sigma: [0.02, 0.02, 0.03], radius_sigma: 0.006}
    - {name: shadow 1, feature: hole, position: [4.4, 5.9, 0.2], probability: 0.5,
       radius: 0.12, sigma: [0.02, 0.02, 0.03], radius_sigma: 0.006}
    - {name: shadow 2, feature: hole, position: [7.9, 2.0, 0.15], probability: 0.5,
       radius: 0.12, sigma: [0.02, 0.02, 0.03], radius_sigma: 0.006}
  clutter:
    - {feature: face, rate: 0.03, radius: 0.07, radius_sigma: 0.01, z_range: [0.1, 1.2]}
    - {feature: heat, rate: 0.02, radius: 0.1, radius_sigma: 0.03, z_range: [0.0, 1.0]}
    - {feature: hole, rate: 0.03, radius: 0.1, radius_sigma: 0.03, z_range: [0.05, 0.8]}

robots:
  - name: robot
    position: [1.0, 1.5]
    yaw_deg: 0.0
    radius: 0.3
    waypoints:
      # Look at the objects of 6.2 from the start, as in 6.2.
      - {position: [1.0, 1.5], dwell: 15.0, yaw_deg: 0}
      - {position: [2.0, 2.5], speed: 0.3, dwell: 8.0, yaw_deg: 90}
      - {position: [3.0, 4.7], speed: 0.3}
      - {position: [5.0, 4.7], speed: 0.3, dwell: 8.0, yaw_deg: 90}
      - {position: [6.5, 4.5], speed: 0.3, dwell: 8.0, yaw_deg: 0}
      - {position: [6.0, 3.0], speed: 0.3, dwell: 8.0, yaw_deg: 0}
      - {position: [6.0, 1.2], speed: 0.3, dwell: 8.0, yaw_deg: 0}
      - {position: [5.5, 1.5], speed: 0.3, dwell: 8.0, yaw_deg: -90}
      - {position: [5.0, 2.0], speed: 0.3, dwell: 8.0, yaw_deg: 180}
      - {position: [5.0, 3.0], speed: 0.3, dwell: 8.0, yaw_deg: 180}
      - {position: [5.0, 4.7], speed: 0.3}
      - {position: [3.0, 4.7], speed: 0.3}
      - {position: [1.5, 2.5], speed: 0.3, dwell: 10.0, yaw_deg: 180}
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
        rate_hz: 10.7
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        height: 0.5
        p_seen: 0.7
        p_unseen: 0.4
        detectors: [heat]

# The 3D arena of the sensor-level run (`victimfusion run moving-robot --sensor-level`):
# the objects above as things the detectors must find in rendered frames. The
# outer walls and wall B are the map's walls extruded to 1.2 m; wall A and the
# east and north walls are given here with their holes (boxes behind the
# wall, a heating pad at the back of the heated ones). Victims are baby dolls
# (4.2.2), warm from their heating pads; "Person 3" sits in a hole whose pad
# has switched itself off (6.3). The false faces, the warm patch on wall A
# and the dark places are decoys.
arena:
  walls_from_map: 1.2
  walls:
    # Wall A (front facing west).
    - start: [4.0, 0.0]
      end: [4.0, 3.6]
      openings:
        - {name: Hole 1, at: 0.5, z: 0.35, width: 0.26}
        - {name: Heated Hole 1, at: 1.2, z: 0.35, width: 0.26, heat_c: 40.0}
        # Seen from the east room, a hole through the wall (Table 6.15: grazing angles).
        - {name: Hole 4, at: 1.8, z: 0.30, width: 0.26, recess_m: null}
    # East wall (front facing west).
    - start: [8.0, 0.0]
      end: [8.0, 6.0]
      openings:
        - {name: Hole P2, at: 1.0, z: 0.40, width: 0.26, heat_c: 40.0}
        - {name: Hole P3, at: 2.8, z: 0.40, width: 0.26}
        - {name: Hole 2, at: 4.5, z: 0.30, width: 0.26}
    # North wall (front facing south).
    - start: [8.0, 6.0]
      end: [0.0, 6.0]
      openings:
        - {name: Hole 3, at: 2.5, z: 0.30, width: 0.26}
  victims:
    - {name: Person 1, kind: doll, position: [3.7, 2.2, 0.25], yaw_deg: 180, body_c: 38.0,
       skin_c: 34.0}
    - {name: Person 2, kind: doll, position: [8.25, 1.0, 0.41], yaw_deg: 180, hole: Hole P2}
    - {name: Person 3, kind: doll, position: [8.25, 2.8, 0.41], yaw_deg: 180, hole: Hole P3}
    - {name: Face 1, type: face, kind: doll, position: [5.5, 0.06, 0.30], yaw_deg: 90}
  qr_sheets:
    - name: QR Code Sheet 1
      position: [3.99, 2.9, 0.5]
      yaw_deg: 180
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
    - name: QR Code Sheet 2
      position: [1.5, 3.99, 0.6]
      yaw_deg: -90
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
    - name: QR Code Sheet 3
      position: [5.0, 5.99, 0.6]
      yaw_deg: -90
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
    - name: QR Code Sheet 4
      position: [7.99, 5.0, 0.6]
      yaw_deg: 180
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
    - name: QR Code Sheet 5
      position: [6.0, 0.01, 0.6]
      yaw_deg: 90
      codes: [{size_m: 0.09, offset: [0.0, 0.07], feature: qr_big},
              {size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}]
  decoys:
    # Figure 6.4(a): a face on a poster (the thesis: an eye chart).
    - {name: eye chart, kind: poster, position: [0.01, 3.0, 0.9], yaw_deg: 0}
    # Figure 6.4(b): faces in the wood grain (size_m: what the face detector's box
    # and the depth make of them; not all of them the wrong size).
    - {name: wood grain 1, kind: wood_face, position: [4.01, 2.6, 0.5], yaw_deg: 0}
    - {name: wood grain 2, kind: wood_face, position: [7.99, 3.6, 0.7], yaw_deg: 180}
    - {name: wood grain 3, kind: wood_face, position: [3.99, 0.2, 0.6], yaw_deg: 180}
    # Warm on wall A (Figure 4.5(a)'s projected heat) and a radiator in the east room.
    - {name: heat on wall, kind: warm_reflection, position: [3.99, 3.2, 0.6], yaw_deg: 180}
    - {name: radiator, kind: radiator, position: [7.0, 0.01, 0.35], yaw_deg: 90}
    # Dark places the hole detector may take for holes.
    - {name: dark corner, kind: dark_corner, position: [0.01, 2.0, 0.2], yaw_deg: 0}
    - {name: shadow 1, kind: dark_corner, position: [4.4, 5.99, 0.2], yaw_deg: -90}
    - {name: shadow 2, kind: dark_corner, position: [7.99, 2.0, 0.15], yaw_deg: 180}
