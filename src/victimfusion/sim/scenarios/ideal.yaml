# Thesis 6.1 "Test Under Ideal Conditions" (Figure 6.1).
#
# The robot and its sensor head do not move and have a close-up view of two
# objects: a victim (baby doll and heating pad inside a hole) and a QR code
# sheet with a big and a small code. "The Kinect runs for 228 cycles and the
# thermal camera runs for 505 cycles": 76 s at 3 Hz and 6.644 Hz.
#
# Detector statistics: detection rates from Table 6.1 (face, heat and hole
# found in every frame, never a false feature; QR big 140/228 = 0.614, QR
# small 194/228 = 0.8509, no false QR code), position and radius noise from
# Table 6.2 (sigma_X, sigma_Y, sigma_Z, sigma_radius per detector). The thesis
# gives one QR row in Table 6.2; both codes use it.
name: ideal
description: "Thesis 6.1: standing robot, close-up view of a victim in a hole and a QR sheet"
seed: 61
duration: 76.0

map:
  resolution: 0.05
  bounds: [-1.0, -2.0, 2.5, 2.0]
  walls:
    - {start: [-0.9, -1.9], end: [2.4, -1.9]}
    - {start: [2.4, -1.9], end: [2.4, 1.9]}
    - {start: [2.4, 1.9], end: [-0.9, 1.9]}
    - {start: [-0.9, 1.9], end: [-0.9, -1.9]}
    # The box wall the victim's hole and the QR sheet are in.
    - {start: [1.35, -1.0], end: [1.35, 1.0]}

feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}
  hole: {type: hole, label: Hole}
  qr_big: {type: qr, label: QR Code (big)}
  qr_small: {type: qr, label: QR Code (small)}

object_types:
  victim_in_hole:
    type: victim
    features:
      # Table 6.1 face: TP 228 of P 228.  Table 6.2 face sigma.
      - {feature: face, probability: 1.0, radius: 0.07, offset: [0.0, 0.0, 0.04],
         sigma: [0.0018686, 0.0019379, 0.0013968], radius_sigma: 0.00070899,
         size_m: 0.12, size_sigma: 0.015}
      # Table 6.1 heat: never missed.  Table 6.2 heat sigma.
      - {feature: heat, probability: 1.0, radius: 0.10, offset: [0.02, 0.0, 0.0],
         sigma: [0.0014698, 0.0013266, 0.0049055], radius_sigma: 0.00318,
         temperature_c: 37.0, temperature_sigma: 1.0}
      # Table 6.1 hole: TP 228 of P 228.  Table 6.2 hole sigma.
      - {feature: hole, probability: 1.0, radius: 0.12,
         sigma: [0.0015146, 0.0015270, 0.0011861], radius_sigma: 0.00054422}
  qr_sheet:
    type: qr_code
    features:
      # Table 6.1 QR Code (big): 140 / 228 = 0.614.  Table 6.2 QR sigma.
      - {feature: qr_big, probability: 0.614, radius: 0.06, offset: [0.0, 0.07, 0.0],
         sigma: [0.0017155, 0.001303, 0.00085959], radius_sigma: 0.00035556}
      # Table 6.1 QR Code (small): 194 / 228 = 0.8509.
      - {feature: qr_small, probability: 0.8509, radius: 0.03, offset: [0.0, -0.07, 0.0],
         sigma: [0.0017155, 0.001303, 0.00085959], radius_sigma: 0.00035556}

objects:
  - {name: Person 1, type: victim_in_hole, position: [1.25, 0.25, 0.35]}
  - {name: QR Code Sheet 1, type: qr_sheet, position: [1.28, -0.35, 0.40]}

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
        # A face or QR code the detector misses says less than a missed hole.
        p_unseen_by: {face: 0.45, qr: 0.48}
        p_seen_by: {qr: 0.9}
        detectors: [face, hole, qr]
      - name: thermal
        rate_hz: 6.644
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        height: 0.5
        p_seen: 0.7
        p_unseen: 0.4
        detectors: [heat]

# The 3D arena of the sensor-level run (`victimfusion run ideal --sensor-level`):
# the same scene rendered for the Kinect (colour + depth) and the thermal camera,
# so the real detectors find (or miss) the features. The box wall at x = 1.35
# has the hole with the baby doll and the heating pad in the recess behind it,
# and the QR sheet with a big and a small code beside it.
arena:
  walls_from_map: 1.2
  walls:
    # Its front (the left of start -> end) faces the robot.
    - start: [1.35, -1.0]
      end: [1.35, 1.0]
      height: 1.0
      texture: wood
      openings:
        - {name: Hole 1, at: 1.25, z: 0.35, width: 0.26, recess_m: 0.35, heat_c: 40.0}
  victims:
    - {name: Person 1, kind: doll, position: [1.64, 0.25, 0.36], yaw_deg: 180, hole: Hole 1}
  qr_sheets:
    - name: QR Code Sheet 1
      position: [1.345, -0.35, 0.40]
      yaw_deg: 180
      codes:
        - {text: "ideal-big", size_m: 0.09, offset: [0.0, 0.07], feature: qr_big}
        - {text: "ideal-small", size_m: 0.045, offset: [0.0, -0.07], feature: qr_small}
