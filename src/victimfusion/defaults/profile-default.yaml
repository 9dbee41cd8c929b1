# The default profile: the thesis' rules (config.yaml) with the improvements
# below merged onto them. `profile: thesis` in a config file (or
# `load_config(profile="thesis")`) leaves them out and reproduces the thesis
# and its tables (chapter 6). Every key here is documented in config.yaml or
# in README.md, "Configuration".

object_types:
  # Lone motion is not a victim by itself (a curtain, a fan): a motion track
  # without a face or heat is a `motion` object. Motion with heat or a face
  # still scores highest as a victim (eq. 4.29).
  motion:
    weights: {face: -2.0, heat: -2.0, hole: -2.0, motion: 1.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [0.0, 0.8, 0.2]
