# The default profile: the thesis' rules (config.yaml) with the improvements
# below merged onto them. `profile: thesis` in a config file (or
# `load_config(profile="thesis")`, `victimfusion run --profile thesis`)
# leaves them out and reproduces the thesis and its tables (chapter 6). The
# equations E1/E2 are explained in README.md, "What the world model does".

# Classification with contrary evidence (eq. E1/E2): each object type's
# posterior from how often each feature type's sensors looked at the object's
# place and how often they saw the type there. `method: thesis` is eq.
# 4.29/4.30 with the Table 4.1 weights (still used when the operator has
# verified an object).
classify:
  method: evidence
  # The operating point favours recall (classify.py, recall_operating_point): an
  # object whose victim types hold a third of the posterior or more is at least a
  # possible_victim for the operator (a miss costs more than twice a false look).
  possible_victim_at: 0.33

# Track merging (tracking/merge.py): two tracks of one type whose centres stay
# within 1.5 summed radii (eq. 4.9 score below max_score, the new-track gate:
# each would take the other's features) for min_duration stream
# seconds become the older one, so one face never makes two victims.
# detection_rate (d_X of eq. E1): faces and holes are found in fewer frames
# at an angle or a distance (Table 6.15, 6.2), so a face found in 20 % of the
# frames still counts as there (E1 prefers "present" above about 15 %).
feature_types:
  face: {merge: {max_score: 1.5, min_duration: 1.0}, detection_rate: 0.4}
  heat: {merge: {max_score: 1.5, min_duration: 1.0}}
  hole: {merge: {max_score: 1.5, min_duration: 1.0}, detection_rate: 0.4}
  motion: {merge: {max_score: 1.5, min_duration: 1.0}}
  qr: {merge: {max_score: 1.5, min_duration: 1.0}}
  # Life signs that are not images (thesis 7.1; detectors co2 and sound below).
  # A CO2 feature sits at the sensor with the sensor's range as its radius (it
  # has no direction); a sound feature lies on the bearing of a microphone
  # pair, cast through the map like heat, or at the sensor with one
  # microphone. d_X / f_X: inside a victim's plume most CO2 readings are
  # high, and other people, engines and fire raise it too; a victim calls now
  # and then (a 0.25 s block hears a voice in about a third of the looks), and
  # a rescuer's voice or a radio is heard sometimes where no victim is.
  # new_track_score 0.3: CO2 features 1.5 m apart (0.3 x their summed 2.5 m
  # radii) are different places; with 1.5 one track would average a whole corridor.
  # founds_object false: a CO2 sphere joins the objects it reaches, but one heat
  # track with several CO2 tracks around it is one object, not one per CO2 track.
  co2: {detection_rate: 0.7, false_alarm_rate: 0.05, shared: true, fusion_weight: 0.2,
        new_track_score: 0.3, founds_object: false, color: [0.6, 0.6, 0.6]}
  sound: {detection_rate: 0.3, false_alarm_rate: 0.03, shared: true, fusion_weight: 0.5,
          color: [1.0, 0.75, 0.0]}

# Fusion with the tracks' extent: tracks of two types share an object only
# while d / (r_a + r_b) <= max_pair_score (the eq. 4.9 score), besides
# penalty_no_feature. A victim's face and body heat (0.2 m apart, radii 0.07
# and 0.15: 0.9) fuse; a face in the wood grain 0.3 m from a heated hole's
# heat blob (radii 0.07 and 0.1: 1.8) does not.
#
# Fusion with uncertainty (fusion/hypothesis.py, add_cost): adding a track costs
# penalty_no_feature * d_M / gate, d_M the distance in standard deviations of
# the tracks' position variance plus their radius squared (as Hector's object
# tracker gates), instead of the thesis' metres. A thermal blob placed by ray
# casting on the wall behind a person (radius 0.35 m, 0.55 m from the face) is
# 1.5 sigma away and joins the face; a well-placed face 0.55 m from a small
# blob would be 4 sigma away. `{method: distance}` is the thesis' metres.
fusion:
  max_pair_score: 1.5
  cost: {method: mahalanobis, gate: 2.0}

object_types:
  # pi_o,X (eq. E1): the chance that an object of each type carries each
  # feature type where a sensor of that type could see it. A victim shows its
  # face and warmth; it may lie in a hole or move. The operator's types are
  # reached only by verification and take no part. `prior`: a type that needs
  # two kinds of evidence (a heated hole, a victim) starts at half the prior
  # of the others, so a hole no thermal camera has looked at is a hole, and a
  # face no thermal camera has looked at is a face (as eq. 4.29 has it).
  face:         {presence: {face: 0.9,  heat: 0.05, hole: 0.05, motion: 0.05, qr: 0.05,
                            co2: 0.05, sound: 0.05}}
  heat_source:  {presence: {face: 0.05, heat: 0.9,  hole: 0.05, motion: 0.05, qr: 0.05,
                            co2: 0.1, sound: 0.05},
                 weights: {co2: -1.0, sound: -1.0}}
  heated_hole:  {presence: {face: 0.05, heat: 0.9,  hole: 0.9,  motion: 0.05, qr: 0.05,
                            co2: 0.1, sound: 0.05},
                 weights: {co2: -1.0, sound: -1.0}, prior: 0.5}
  hole:         {presence: {face: 0.05, heat: 0.05, hole: 0.9,  motion: 0.05, qr: 0.05,
                            co2: 0.05, sound: 0.05}}
  # `optional` (asymmetric evidence, E4): the signs a victim need not show. An
  # unconscious victim does not move or call, and its CO2 reaches the robot's
  # sensor only from close by; it need not lie in a hole. Looks that saw none
  # of them never count against a victim (classify.py); the contrary evidence
  # is what the place must show from where the robot stood: body heat in a
  # thermal view, a face where a camera looked.
  victim:       {presence: {face: 0.7,  heat: 0.9,  hole: 0.3,  motion: 0.5,  qr: 0.05,
                            co2: 0.6, sound: 0.3},
                 optional: [motion, co2, sound, hole],
                 weights: {co2: 0.5, sound: 0.5}, prior: 0.5,
                 # Physical attributes (E3): a body is 28-38 C at the skin seen through
                 # clothes (a heating pad up to 41 C), a face (adult or doll) 0.08-0.28 m
                 # high; a radiator at 60 C or a poster's 0.45 m face is no person.
                 attributes: {temperature_c: {min: 28.0, max: 41.0, sigma: 2.0},
                              size_m: {min: 0.08, max: 0.28, sigma: 0.03}}}
  qr_code:      {presence: {face: 0.05, heat: 0.05, hole: 0.05, motion: 0.05, qr: 0.9,
                            co2: 0.05, sound: 0.05}}
  # Lone motion is not a victim by itself (a curtain, a fan): a motion track
  # without a face or heat is a `motion` object. With eq. 4.29 (method
  # thesis) motion with heat or a face still scores highest as a victim.
  motion:
    weights: {face: -2.0, heat: -2.0, hole: -2.0, motion: 1.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    presence: {face: 0.05, heat: 0.05, hole: 0.05, motion: 0.9, qr: 0.05, co2: 0.1, sound: 0.1}
    color: [0.0, 0.8, 0.2]
  # Heard or smelled, never seen (behind a wall, under rubble): a
  # `possible_victim`, reported to the operator with its own type and colour
  # so a team goes to look, and kept apart from the victims a camera
  # confirmed (README, "Feature detectors"). A lone CO2 track only says
  # "someone may be within the sensor's range of here": a `co2_source`, as a
  # lone heat track is a heat_source. Table 4.1-style weights (eq. 4.29:
  # method thesis, verified objects) and presence (eq. E1).
  possible_victim:
    weights: {face: -2.0, heat: 0.5, hole: 0.0, motion: 0.0, qr: -2.0, co2: 0.5, sound: 1.0,
              verified_victim: -5.0, false_victim: -5.0}
    presence: {face: 0.05, heat: 0.3, hole: 0.3, motion: 0.2, qr: 0.05, co2: 0.6, sound: 0.9}
    optional: [motion, co2, sound, hole]
    prior: 0.5
    # a possible victim is a person too: an engine at 75 C beside a plume is none
    attributes: {temperature_c: {min: 28.0, max: 41.0, sigma: 2.0}}
    color: [1.0, 0.5, 1.0]
  co2_source:
    weights: {face: -2.0, heat: -2.0, hole: -2.0, motion: 0.0, qr: -2.0, co2: 1.0, sound: -2.0,
              verified_victim: -5.0, false_victim: -5.0}
    presence: {face: 0.05, heat: 0.05, hole: 0.05, motion: 0.05, qr: 0.05, co2: 0.9, sound: 0.05}
    color: [0.6, 0.6, 0.6]

# The detectors of the CO2 sensor and the microphones (README, "Feature
# detectors"). They run only on sensors that deliver their samples (replay's
# `sensors.co2` / `sensors.audio`, the simulator's life sensors).
#
# Faces with YuNet (`method: yunet`: OpenCV's CNN face detector, its model
# bundled): on the same images (benchmarks/bench_face.py) it finds more faces
# than the Haar cascade at every size from 30 px, rotated in the plane, dark and
# half covered, with fewer false ones, in a third of the time. On a 480x360
# image (scaling_factor 0.75, ~15 ms a frame on one core) with min_size_px
# 16 it finds an adult's face to 3 m and a baby doll's 0.10 m face to about
# 2 m (the thesis profile's half-size cascade: 2 m and 1 m), and on every
# 30 Hz frame the camera's detectors stay within its 33 ms (bench_detectors.py:
# worst frame 27 ms). Full size finds the doll to 2.5 m but costs ~20 ms a
# frame (over budget on some frames at 30 Hz); half size (6 ms) loses the doll
# beyond 1.3 m. The thesis profile keeps the cascade at 3 Hz.
detectors:
  # Heat (detectors/heat.py, segmentation warm): everything 3 C above the ambient
  # (the frame's median), however hot, so a 60 C radiator is one blob at 60 C, its
  # core merged with its rim, and a 75 C engine is found at all; the victim's
  # temperature band (above) decides what is a person. The thesis' 25-50 C range
  # finds such a radiator only as 35 C rim blobs that say "person".
  thermal_heat: {segmentation: warm}
  co2:
    type: co2
  microphones:
    type: sound
  kinect_face_person: {method: yunet, use_scaling: true, scaling_factor: 0.75, frame_rate: 30.0,
                       min_size_px: 16}
  kinect_face_doll: {method: yunet, use_scaling: true, scaling_factor: 0.75, frame_rate: 30.0,
                     min_size_px: 16}
