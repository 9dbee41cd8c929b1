# A victim walking past the robot (thesis 7.1: "track objects that move").
#
# The robot stands in a hall and looks east. A conscious victim walks at
# 0.5 m/s from the south, 3 m in front of the robot, across the whole field
# of view, and stops at the north wall (6.4 m in 12.8 s); a second victim lies
# still and waves an arm (motion without displacement). With the static
# position estimators (`position: {method: mean}`) the walker's tracks lag
# behind it, every few frames a feature falls outside the eq. 4.9 gate and
# starts a new track: a chain of tracks and objects along the path. With
# `position: {method: cv_kalman}` each feature type keeps one track that
# follows it.
#
#   victimfusion run walking-victim
#   victimfusion run walking-victim --config cv.yaml   # cv.yaml: position: {method: cv_kalman}
name: walking-victim
description: "A victim walks at 0.5 m/s past the standing robot; another waves an arm"
seed: 71
duration: 24.0

map:
  resolution: 0.05
  bounds: [0.0, 0.0, 8.0, 8.0]
  walls:
    - {start: [0.0, 0.0], end: [8.0, 0.0]}
    - {start: [8.0, 0.0], end: [8.0, 8.0]}
    - {start: [8.0, 8.0], end: [0.0, 8.0]}
    - {start: [0.0, 8.0], end: [0.0, 0.0]}

feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}
  motion: {type: motion, label: Motion}

object_types:
  walking_person:
    type: victim
    features:
      # Sigma as the Kinect's faces and the thermal camera's blobs of 6.3 (Table 6.11).
      - {feature: face, probability: 0.8, radius: 0.07, offset: [0.0, 0.0, 0.0],
         sigma: [0.066356, 0.044867, 0.032872], radius_sigma: 0.0029309}
      - {feature: heat, probability: 0.85, radius: 0.15, offset: [0.0, 0.0, -0.2],
         sigma: [0.047901, 0.021553, 0.024331], radius_sigma: 0.028772}
      - {feature: motion, probability: 0.7, radius: 0.25, offset: [0.0, 0.0, -0.3],
         sigma: [0.05, 0.05, 0.05], radius_sigma: 0.02}
  waving_person:
    type: victim
    features:
      - {feature: face, probability: 0.8, radius: 0.07,
         sigma: [0.066356, 0.044867, 0.032872], radius_sigma: 0.0029309}
      - {feature: heat, probability: 0.85, radius: 0.15, offset: [0.0, 0.2, -0.05],
         sigma: [0.047901, 0.021553, 0.024331], radius_sigma: 0.028772}
      # The waving arm.
      - {feature: motion, probability: 0.6, radius: 0.15, offset: [0.0, -0.3, 0.1],
         sigma: [0.05, 0.05, 0.05], radius_sigma: 0.02}

objects:
  - name: Walking Person
    type: walking_person
    position: [4.0, 0.8, 1.5]
    motion: {kind: walking, speed: 0.5, path: [[4.0, 7.2]], start: 0.0}
  - name: Waving Person
    type: waving_person
    position: [5.5, 3.0, 0.3]
    motion: {kind: waving}

robots:
  - name: robot
    position: [1.0, 4.0]
    yaw_deg: 0.0
    radius: 0.3
    sensors:
      - name: kinect
        rate_hz: 3.0
        view_distance: 6.0
        view_angle_deg: 100.0
        v_fov_deg: 80.0
        min_range: 0.5
        height: 0.8
        p_seen: 0.7
        p_unseen: 0.4
        detectors: [face, motion]
      - name: thermal
        rate_hz: 10.7
        view_distance: 6.0
        view_angle_deg: 100.0
        v_fov_deg: 80.0
        height: 0.8
        p_seen: 0.7
        p_unseen: 0.4
        detectors: [heat]
