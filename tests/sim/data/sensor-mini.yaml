# A small, fast sensor-level scenario for the tests: a standing robot, 2 s at
# 2 Hz (Kinect) and 4 Hz (thermal); a person (the astronaut photo) in front of
# a wall, a hole with a heating pad in it, a QR sheet, a radiator decoy.
name: sensor-mini
seed: 5
duration: 2.0
map:
  resolution: 0.05
  bounds: [-1.0, -2.0, 3.0, 2.0]
  walls:
    - {start: [-0.9, -1.9], end: [2.9, -1.9]}
    - {start: [2.9, -1.9], end: [2.9, 1.9]}
    - {start: [2.9, 1.9], end: [-0.9, 1.9]}
    - {start: [-0.9, 1.9], end: [-0.9, -1.9]}
    - {start: [1.8, -1.5], end: [1.8, 1.5]}
feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}
  hole: {type: hole, label: Hole}
  qr: {type: qr, label: QR Code}
object_types:
  person:
    type: victim
    features:
      - {feature: face, probability: 1.0, radius: 0.1}
robots:
  - name: robot
    position: [0.0, 0.0]
    sensors:
      - {name: kinect, rate_hz: 2.0, view_distance: 4.0, view_angle_deg: 57.0, v_fov_deg: 43.0,
         min_range: 0.5, height: 0.5, detectors: [face, hole, qr]}
      - {name: thermal, rate_hz: 4.0, view_distance: 4.0, view_angle_deg: 57.0, v_fov_deg: 43.0,
         height: 0.5, detectors: [heat]}
arena:
  walls_from_map: 1.2
  walls:
    - start: [1.8, -1.5]
      end: [1.8, 1.5]
      height: 1.2
      openings:
        - {name: Hole 1, at: 2.2, z: 0.35, width: 0.26, recess_m: 0.3, heat_c: 40.0}
  victims:
    - {name: Person 1, position: [1.3, 0.0, 0.55], yaw_deg: 180}
  qr_sheets:
    - name: Sheet 1
      position: [1.79, -0.55, 0.5]
      yaw_deg: 180
      size: [0.3, 0.3]
      codes:
        - {text: "mini-qr", size_m: 0.16}
  decoys:
    - {name: Radiator, kind: radiator, position: [1.78, -1.2, 0.3], yaw_deg: 180}
