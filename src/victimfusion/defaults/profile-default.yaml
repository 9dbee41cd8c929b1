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

# Fusion with the tracks' extent: tracks of two types share an object only
# while d / (r_a + r_b) <= max_pair_score (the eq. 4.9 score), besides
# penalty_no_feature. A victim's face and body heat (0.2 m apart, radii 0.07
# and 0.15: 0.9) fuse; a face in the wood grain 0.3 m from a heated hole's
# heat blob (radii 0.07 and 0.1: 1.8) does not.
fusion:
  max_pair_score: 1.5

object_types:
  # pi_o,X (eq. E1): the chance that an object of each type carries each
  # feature type where a sensor of that type could see it. A victim shows its
  # face and warmth; it may lie in a hole or move. The operator's types are
  # reached only by verification and take no part. `prior`: a type that needs
  # two kinds of evidence (a heated hole, a victim) starts at half the prior
  # of the others, so a hole no thermal camera has looked at is a hole, and a
  # face no thermal camera has looked at is a face (as eq. 4.29 has it).
  face:         {presence: {face: 0.9,  heat: 0.05, hole: 0.05, motion: 0.05, qr: 0.05}}
  heat_source:  {presence: {face: 0.05, heat: 0.9,  hole: 0.05, motion: 0.05, qr: 0.05}}
  heated_hole:  {presence: {face: 0.05, heat: 0.9,  hole: 0.9,  motion: 0.05, qr: 0.05},
                 prior: 0.5}
  hole:         {presence: {face: 0.05, heat: 0.05, hole: 0.9,  motion: 0.05, qr: 0.05}}
  victim:       {presence: {face: 0.7,  heat: 0.9,  hole: 0.3,  motion: 0.5,  qr: 0.05},
                 prior: 0.5}
  qr_code:      {presence: {face: 0.05, heat: 0.05, hole: 0.05, motion: 0.05, qr: 0.9}}
  # Lone motion is not a victim by itself (a curtain, a fan): a motion track
  # without a face or heat is a `motion` object. With eq. 4.29 (method
  # thesis) motion with heat or a face still scores highest as a victim.
  motion:
    weights: {face: -2.0, heat: -2.0, hole: -2.0, motion: 1.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    presence: {face: 0.05, heat: 0.05, hole: 0.05, motion: 0.9, qr: 0.05}
    color: [0.0, 0.8, 0.2]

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
  kinect_face_person: {method: yunet, use_scaling: true, scaling_factor: 0.75, frame_rate: 30.0,
                       min_size_px: 16}
  kinect_face_doll: {method: yunet, use_scaling: true, scaling_factor: 0.75, frame_rate: 30.0,
                     min_size_px: 16}
