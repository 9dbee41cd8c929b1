# A victim the cameras cannot see (thesis 7.1: "sensors that are not cameras").
#
# The robot drives along a corridor. One victim sits in the corridor against
# the south wall: the Kinect finds its face, the thermal camera its heat, and
# it breathes (CO2). The other lies in the room behind the corridor's north
# wall, 0.15 m behind it, where no camera can look: it breathes and calls for
# help now and then. The robot's CO2 sensor and its microphone pair (0.3 m
# apart along the robot, facing left: the north wall; a pair cannot tell front
# from back, so the robot never turns its back on the wall while it can hear
# the voice) give the only evidence
# of it, through the real detectors (sim/life_run.py): the voice's bearing
# from the time difference of arrival is cast through the map onto the wall,
# like a heat blob, and the CO2 sensor smells both victims within its 2.5 m.
#
# What is reported (docs/concepts/detectors.md, "Heard or smelled, never
# seen"): the corridor victim as a
# `victim`; the hidden one as a `possible_victim` (heard and smelled, never
# seen, though the cameras looked at its wall); the CO2 tracks where the robot
# stood in a plume are area reports (radius 2.5 m). Needs the default profile (the
# thesis profile has no co2 or sound feature types). The cameras' detection
# rates are those of the moving-robot scenario (Table 6.10: face and heat
# found in about 0.8 of the frames they could be).
name: hidden-victim
description: "7.1: a victim behind a wall, heard and smelled but never seen, and one in view"
seed: 71

map:
  resolution: 0.05
  bounds: [0.0, 0.0, 9.0, 5.0]
  walls:
    - {start: [0.0, 0.0], end: [9.0, 0.0]}
    - {start: [9.0, 0.0], end: [9.0, 5.0]}
    - {start: [9.0, 5.0], end: [0.0, 5.0]}
    - {start: [0.0, 5.0], end: [0.0, 0.0]}
    # The corridor's north wall: the room behind it has no opening.
    - {start: [0.0, 2.5], end: [9.0, 2.5]}

feature_types:
  face: {type: face, label: Face}
  heat: {type: heat, label: Heat}

object_types:
  sitting_victim:
    type: victim
    features:
      - {feature: face, probability: 0.8, radius: 0.07, offset: [0.0, 0.0, 0.05],
         sigma: [0.03, 0.03, 0.03], radius_sigma: 0.003}
      - {feature: heat, probability: 0.85, radius: 0.10, offset: [0.0, 0.0, -0.10],
         sigma: [0.03, 0.02, 0.02], radius_sigma: 0.02}
    life_signs:
      co2: {excess_ppm: 1500.0, decay_length_m: 1.2, rise_time_s: 20.0}
  # Behind the wall: what the system can know of it is "possibly a victim".
  hidden_victim:
    type: possible_victim
    features:
      # Its face and heat exist, but no camera can see them through the wall.
      - {feature: face, probability: 0.8, radius: 0.07, sigma: [0.03, 0.03, 0.03],
         radius_sigma: 0.003}
      - {feature: heat, probability: 0.85, radius: 0.10, offset: [0.0, 0.0, -0.10],
         sigma: [0.03, 0.02, 0.02], radius_sigma: 0.02}
    life_signs:
      co2: {excess_ppm: 2500.0, decay_length_m: 1.5, rise_time_s: 20.0}
      # Calls through the wall, muffled: -26 dBFS at 1 m, 1.5 s every 3 s.
      voice: {level_dbfs: -26.0, call_every_s: 3.0, call_length_s: 1.5}
      mouth_height: 0.1

objects:
  - {name: Person 1, type: sitting_victim, position: [2.5, 0.12, 0.30]}
  - {name: Person 2, type: hidden_victim, position: [5.5, 2.65, 0.30]}

robots:
  - name: robot
    position: [0.8, 1.3]
    yaw_deg: 0.0
    radius: 0.3
    waypoints:
      - {position: [0.8, 1.3], dwell: 5.0, yaw_deg: 0}
      # Look at the corridor victim.
      - {position: [2.0, 1.3], speed: 0.3, dwell: 15.0, yaw_deg: -45}
      - {position: [5.0, 1.3], speed: 0.3, dwell: 10.0, yaw_deg: 0}
      # Look at the north wall, where the voice came from.
      - {position: [5.0, 1.3], dwell: 10.0, yaw_deg: 60}
      - {position: [8.0, 1.3], speed: 0.3, dwell: 5.0, yaw_deg: 0}
    sensors:
      - name: kinect
        rate_hz: 3.0
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        min_range: 0.5
        height: 0.5
        detectors: [face]
      - name: thermal
        rate_hz: 10.0
        view_distance: 4.0
        view_angle_deg: 57.0
        v_fov_deg: 43.0
        height: 0.5
        detectors: [heat]
    life_sensors:
      - name: co2_sensor
        kind: co2
        rate_hz: 2.0
        height: 0.4
        ambient_ppm: 450.0
        drift_ppm_per_min: 2.0
        noise_ppm: 10.0
        detector: {max_range_m: 2.5, threshold_ppm: 250.0}
      - name: mic_pair
        kind: microphone
        rate_hz: 4.0
        block_s: 0.25
        height: 0.4
        # Facing left (the north wall); the two microphones 0.3 m apart along the robot.
        yaw_deg: 90.0
        mics: [[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]]
        sample_rate_hz: 16000
        noise_dbfs: -60.0
        detector: {max_range_m: 6.0, min_radius_m: 0.4}

# The 3D arena of the sensor-level run (`victimfusion run hidden-victim --sensor-level`):
# the corridor's walls extruded to 1.2 m; two persons, the second behind the wall.
# The CO2 sensor and the microphones are simulated as above in both runs.
arena:
  walls_from_map: 1.2
  victims:
    - {name: Person 1, kind: person, position: [2.5, 0.2, 0.4], yaw_deg: 90, skin_c: 34.0,
       body_c: 36.0}
    - {name: Person 2, type: possible_victim, kind: person, position: [5.5, 2.65, 0.4],
       yaw_deg: -90, skin_c: 34.0, body_c: 36.0}
