# victimfusion's built-in configuration. It reproduces the thesis
# ("Feature based Sensor Fusion for Victim Detection in the Rescue Robotics
# Domain", chapter 4); section and equation numbers below refer to it.
#
# A config file of your own is merged onto this one key by key, so it only
# needs the values it changes. `null` removes an entry of this file (e.g.
# `feature_types: {motion: null}`), and `inherit: false` at the top level
# makes your file stand alone. `victimfusion config show` prints the result,
# `victimfusion config check FILE` validates a file.

# The order of the feature types is the order of the trackers in the object
# fusion (Algorithm 2). Thanks to the N_t term of eq. 4.23 it does not change
# which objects are found, only how ties are broken.
feature_types:
  face:
    # Score of the "new track" hypothesis (4.3, default 1.5 from the thesis'
    # simulator experiments). Assigning a feature to a track scores
    # distance / (radius_track + radius_feature) (eq. 4.9); a feature further
    # than 1.5 summed radii away starts a new track.
    new_track_score: 1.5
    # greedy: Algorithm 1, best hypothesis first (Figure 4.17).
    # global: minimum total score over the batch (linear assignment on the
    # same scores, "new track" as each feature's alternative); 7.1 names the
    # greedy choice as a known weakness when objects are close together.
    assignment: {method: greedy}
    # The position estimator (4.3.1), {method: NAME, ...its parameters}:
    #   static
    #   mean                  eq. 4.10/4.11
    #   kalman                eq. 4.12-4.17, static state; measurement_variance
    #                         (R as a variance in m^2, default 0.01; P_0 = I)
    #   cv_kalman             constant velocity, for moving victims (7.1):
    #                         acceleration_psd (q, m^2/s^3, 0.5; while static:
    #                         static_acceleration_psd, 0), measurement_sigma
    #                         (m, null: radius_sigma_ratio 1.0 x the feature's
    #                         radius), initial_velocity_sigma (m/s, 1.0),
    #                         max_coast (s, 1.0), motion_gate (16.27), min_speed
    #                         (m/s, 0.15); see README "What the world model does"
    position: {method: mean}
    # The probability method (4.3.2): static | detection_rate (eq. 4.18) |
    # sensor (eq. 4.19/4.20). sensor takes an optional clamp: [min, max] of
    # the probability, as OctoMap does, so a track seen for a long time can
    # still change its mind. Off by default as in the thesis: clamping at
    # e.g. 0.97 lets a true victim be deleted after about a dozen frames
    # without detection.
    probability: {method: sensor}
    # Starting probability: 0.5 for the sensor method (4.3.2); the value a
    # static track keeps.
    initial_probability: 0.5
    # Tracks whose probability falls below this are deleted (4.3). The thesis
    # gives no value; 0.1 deletes a single false detection after about eight
    # frames that see nothing there (p_seen 0.7, p_unseen 0.4) and keeps
    # true tracks with low detection rates alive.
    deletion_threshold: 0.1
    # A track counts (is published and fused) once it was assigned this many
    # features; before that it is tentative. 3 keeps a single false detection
    # from ever becoming an object (7: "a minimum number of features is
    # needed at the same location").
    min_features: 3
    # Stream seconds a tentative track (fewer than min_features features) lives
    # without a new feature. A robot driving through clutter leaves single
    # false detections behind that it never sees again; they would live (and
    # cost time) forever. Counted tracks stay (victims do not disappear).
    # null: keep tentative tracks until their probability falls (the thesis).
    tentative_timeout: 60.0
    # Weight of this type in the object position (4.4.1, method weighted).
    fusion_weight: 2.0
    # Marker colour, RGB in [0, 1] (5.5.4).
    color: [1.0, 0.85, 0.0]
  heat:
    # Heat is unspecific: one heat track may belong to several objects
    # (a victim and a heated hole, Figure 4.18).
    shared: true
    fusion_weight: 0.5
    color: [1.0, 0.1, 0.1]
  hole:
    fusion_weight: 2.0
    color: [0.2, 0.4, 1.0]
  motion:
    shared: true
    fusion_weight: 0.5
    color: [0.0, 0.8, 0.2]
  qr:
    # Only features with the same decoded text match a track (4.3).
    text_match: true
    # A sheet holds several codes: up to 3 tracks per object (Figure 4.19).
    max_per_object: 3
    # QR objects hold only QR tracks (4.4).
    exclusive: true
    fusion_weight: 1.0
    color: [0.7, 0.2, 0.9]
  verified_victim:
    # Operator verification (4.6): each one creates its own track with the
    # operator's position and radius and probability 1; deleted only by id.
    # verification: true sets position and probability to
    # static, initial_probability to 1 and min_features to 1.
    verification: true
    fusion_weight: 10.0
    color: [0.0, 1.0, 1.0]
  false_victim:
    verification: true
    fusion_weight: 10.0
    color: [0.5, 0.5, 0.5]

# Object types and their weights per feature type (Table 4.1). A feature type
# left out has weight 0. Score (eq. 4.29) = sum of weight * probability of the
# object's most probable track of each type / sum of the type's positive
# weights (eq. 4.30). The highest score names the object.
object_types:
  face:
    weights: {face: 1.0, heat: -2.0, hole: -2.0, motion: 0.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [1.0, 0.85, 0.0]
  heat_source:
    weights: {face: -2.0, heat: 1.0, hole: -2.0, motion: 0.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [1.0, 0.1, 0.1]
  heated_hole:
    weights: {face: -2.0, heat: 1.0, hole: 1.0, motion: 0.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [1.0, 0.5, 0.0]
  hole:
    weights: {face: -2.0, heat: -2.0, hole: 1.0, motion: 0.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [0.2, 0.4, 1.0]
  victim:
    weights: {face: 1.0, heat: 1.0, hole: 0.0, motion: 1.0, qr: 0.0, verified_victim: -5.0, false_victim: -5.0}
    color: [1.0, 0.0, 1.0]
  qr_code:
    weights: {face: 0.0, heat: 0.0, hole: 0.0, motion: 0.0, qr: 1.0, verified_victim: -5.0, false_victim: -5.0}
    color: [0.7, 0.2, 0.9]
  verified_victim:
    weights: {face: 0.0, heat: 0.0, hole: 0.0, motion: 0.0, qr: 0.0, verified_victim: 1.0, false_victim: -5.0}
    color: [0.0, 1.0, 1.0]
  false_victim:
    weights: {face: 0.0, heat: 0.0, hole: 0.0, motion: 0.0, qr: 0.0, verified_victim: -5.0, false_victim: 1.0}
    color: [0.5, 0.5, 0.5]

fusion:
  # Cost of an object slot left empty (eq. 4.22), in metres: a track joins a
  # hypothesis when it is closer than this to the hypothesis' position, so it
  # is the distance below which tracks are fused. 0.5 m keeps the parts of a
  # victim (face, heat, hole within a box) together and victims in separate
  # boxes apart. The thesis gives no value.
  penalty_no_feature: 0.5
  # Cost of starting an object (eq. 4.23). Every complete hypothesis starts
  # exactly one object, so this shifts all scores alike; it does not change
  # which objects are found.
  penalty_new_object: 1.0
  # sphere (circumscribed sphere) | weighted (eq. 4.24/4.25 with each feature
  # type's fusion_weight) | inverse_radius (eq. 4.26; the default, as it
  # avoids the sphere's problem with large heat tracks, 4.4.1)
  position_method: inverse_radius
  # mean | max | combination (eq. 4.27/4.28; the default, since more tracks
  # never lower an object's probability, 4.4.2)
  probability_method: combination
  # Stream seconds between fusion cycles while messages are handled, so that
  # object ids evolve as on the robot. `never` (or false/off): fuse only after
  # a verification and when a stream ends. Reading the objects never fuses.
  interval: 1.0

# What the world model accepts of a stream, beyond a message's own form.
messages:
  # p_seen and p_unseen of every FeatureBatch must lie in [min, max]: with
  # p_unseen = 1e-300 one message would delete a long-confirmed victim.
  probability_band: [0.01, 0.99]
  # Seconds a stamp may lie ahead of or behind the stream's time (the latest
  # stamp so far); null accepts any jump. One stamp in nanoseconds would
  # otherwise stop the periodic fusion for the rest of the run.
  max_stamp_jump: 3600.0

# The map the trackers' occlusion test casts rays through, so a track hidden
# behind a wall is not counted as unseen (4.3; the raycasting_map node of 5.1;
# a 3D OctoMap as 7.1 proposes). file: a ROS map_server YAML (kind: grid) or
# a binary OctoMap .bt file (kind: octomap), relative to this config file.
# Without a map the visibility test is the field of view alone.
map:
  file: null
  kind: grid
  # Floor and ceiling heights in metres (4.1.2); null = 0.0 and 2.5 for a
  # grid, none for an OctoMap.
  floor: null
  ceiling: null
  # Unexplored cells do not hide a track by default: we do not know that
  # anything is there.
  unknown_occludes: false

# Detector instances (4.2, Table 5.1), used by `victimfusion detect`. The key
# is the instance's name (FeatureBatch.detector); `type` picks the detector;
# feature_type (default: as type) must be one of feature_types above.
detectors:
  # Kinect (RGB-D, 640x480 at 30 Hz); features placed with the depth image (4.1.1).
  kinect_face_person:
    type: face                     # Haar cascade (4.2.2)
    cascade: haarcascade_frontalface_default.xml
    scale_factor: 1.2              # 1.1 finds a few more faces at ~1.5x the cost
    min_neighbors: 4
    min_size_px: 24
    equalize_histogram: false      # the tutorial's equalizeHist: fewer faces, more false ones, slower (bench_face.py)
    face_height_min_m: 0.15        # an adult's face as the cascade frames it
    face_height_max_m: 0.35
    use_scaling: true              # half resolution: ~3.5x faster
    frame_rate: 3.0                # the slowest detector (~25-30 ms a run at half size): 3 times a second
    max_range_m: 4.0
  kinect_face_doll:
    type: face
    feature_type: face             # a doll's face is a victim's face too
    scale_factor: 1.2
    equalize_histogram: false
    face_height_min_m: 0.06        # baby dolls (4.2.2)
    face_height_max_m: 0.15
    use_scaling: true
    frame_rate: 3.0
    max_range_m: 2.5
  kinect_hole:
    type: hole                     # enclosed, deeper regions of the depth image (4.2.3)
    # No reading is unknown, never a step: a hole needs a valid ring around it
    # that is nearer (min_rim_fraction of it; a real camera's shadow band hides
    # about one side), real jumps on its border (not a steep slope) and a clear
    # contrast to the ring's spread.
    use_scaling: true              # half resolution, each pixel the mean of its valid readings: ~3 ms instead of ~8
    gradient_threshold_m_per_px: 0.03
    min_depth_difference_m: 0.05
    hole_size_min_m: 0.05
    hole_size_max_m: 0.8
    hole_position: opening         # at the wall, where ray-cast heat features land
  kinect_motion:
    type: motion                   # depth difference to the previous frame (4.2.4)
    depth_change_threshold_m: 0.1
    min_area_px: 200
    max_camera_speed_m_s: 0.05     # CameraMotionDetector (5.2): off while the camera moves
    camera_still_time_s: 1.0
    frame_rate: 10.0
    probability_seen: 0.6
    probability_unseen: 0.45
  kinect_qr:
    type: qr                       # zxing-cpp; decoded text in the feature's text (4.2.5)
    formats: [QRCode]
    frame_rate: 10.0               # full resolution: small codes need every pixel
    max_range_m: 3.0
    probability_seen: 0.8
    probability_unseen: 0.3
  # Thermal camera (160x120 at 120 Hz); no depth: ray casting through the map (4.1.2).
  thermal_heat:
    type: heat                     # 25-50 degrees C as in the thesis (4.2.6)
    temperature_min_c: 25.0
    temperature_max_c: 50.0
    default_distance_m: 2.0        # without a map or when the cast fails; null drops the feature
    max_range_m: 8.0
    frame_rate: 30.0

# Which topics of a recorded run feed the detectors (`victimfusion replay`).
# Each camera lists candidate topics per input; the first one the recording
# holds is used (`victimfusion replay --list RUN` shows the choice). Images of
# one camera must be registered to each other (same size); they are paired by
# stamp within slop_s, like message_filters.ApproximateTimeSynchronizer. The
# camera's pose is looked up in tf at the image stamp, from map_frame to the
# images' header.frame_id (or `frame`); an optical frame (z forward) is
# recognised by "optical" in its name (or set `optical`). A frame whose
# transform is not known yet waits up to tf_wait_s of stream time, then it is
# dropped and counted: poses are never extrapolated. Each detector runs on the
# frames of every camera that has the images it needs (or only on the cameras
# whose `detectors` list names it). The map for ray casting and occlusion is
# the recording's latest OccupancyGrid on map_topics, unless map.file is set.
sensors:
  map_frame: map
  tf_topics: [/tf]
  tf_static_topics: [/tf_static]
  map_topics: [/map]
  tf_wait_s: 0.5
  tf_cache_s: 10.0
  cameras:
    rgbd:
      # RealSense ROS 2 wrapper first, then the ROS 1 openni/freenect Kinect
      # drivers (the thesis' robot), plain and under a `kinect` namespace.
      color:
        - /camera/color/image_raw
        - /camera/color/image_raw/compressed
        - /camera/rgb/image_color
        - /camera/rgb/image_rect_color
        - /camera/rgb/image_raw
        - /camera/rgb/image_color/compressed
        - /kinect/rgb/image_color
        - /kinect/rgb/image_raw
        # what victimfusion's own simulator records (run --sensor-level --write-bag)
        - /kinect/color/image_raw
      depth:
        - /camera/aligned_depth_to_color/image_raw
        - /camera/aligned_depth_to_color/image_raw/compressedDepth
        - /camera/depth_registered/image_raw
        - /camera/depth_registered/image
        - /camera/depth_registered/hw_registered/image_rect_raw
        - /camera/depth_registered/image_raw/compressedDepth
        - /kinect/depth_registered/image_raw
        - /kinect/depth_registered/image
        - /kinect/depth/image_raw
      camera_info:
        - /camera/color/camera_info
        - /camera/rgb/camera_info
        - /kinect/rgb/camera_info
        - /kinect/color/camera_info
      # A ROS camera-calibration YAML for recordings without CameraInfo.
      camera_file: null
      frame: null
      optical: null
      slop_s: 0.05
      detectors: null
    thermal:
      # 16-bit thermal images, value = degrees C * 10 + 1000 (eq. 4.4).
      thermal:
        - /thermal/image_raw
        - /thermal/image_raw/compressed
        - /thermal/thermal/image_raw
      camera_info: [/thermal/camera_info, /thermal/thermal/camera_info]
      camera_file: null
      frame: null
      optical: null
      slop_s: 0.05
      detectors: null
