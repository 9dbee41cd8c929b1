"""Small synthetic robot recordings (ROS 1 bag, ROS 2 bag with sqlite3 or MCAP storage).

A robot drives along a wall at 0.5 m/s for two seconds, then stands still for
two. Its RGB-D camera (640x480, the Kinect's 58°) and its thermal camera
(160x120, 48°) look sideways (+y, to the robot's left) at a wall 1.5 m away.
On the wall: a poster with a real face (scikit-image's astronaut, her face
0.21 m high as an adult's), a QR sheet (segno), and a hole into a cavity
0.4 m deep. In front of the wall a box stands still while the robot drives
and slides along the wall while it stands still (the moving object of the
motion detector). The thermal image (eq. 4.4) has a 37 °C blob at the face.
The depth image has Kinect-like invalid pixels: speckles, a band without
readings at the left edge and the projector's shadow beside the box.

Topics: the RealSense ROS 2 wrapper's names in the ROS 2 bags, the ROS 1
openni Kinect names in the ROS 1 bag (both are defaults of the ``sensors:``
config), /thermal/image_raw + /thermal/camera_info, /tf (map -> base_link
at 20 Hz), /tf_static (the camera mounts and their optical frames) and /map
(a nav_msgs/OccupancyGrid with the wall).

Encodings differ between the formats so that all decoders are exercised:
ROS 1: rgb8 + 16UC1 + 16UC1 thermal; ROS 2 sqlite3: bgr8 + 32FC1 + mono16;
ROS 2 MCAP: jpeg CompressedImage + compressedDepth png + mono16.

``python scripts/make_example_bag.py`` writes the three next to each other.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from victimfusion.sim.bag import LATCHED_TOPICS, latched_qos

# the publishing node of each topic, as a ROS 1 bag's connection header names it (callerid)
CALLERIDS = {
    "color": "/camera/camera_nodelet_manager", "depth": "/camera/camera_nodelet_manager",
    "info": "/camera/camera_nodelet_manager", "thermal": "/thermal_camera",
    "thermal_info": "/thermal_camera", "tf": "/robot_pose_publisher",
    "tf_static": "/robot_state_publisher", "map": "/map_server",
}

T0 = 1_700_000_000.0  # stamps as on a robot: seconds since the epoch
WALL_Y = 1.5  # the wall's plane in map (y)
WIDTH, HEIGHT, H_FOV = 640, 480, 58.0
T_WIDTH, T_HEIGHT, T_H_FOV = 160, 120, 48.0
RATE_HZ = 10.0
TF_RATE_HZ = 20.0
DRIVE_S, STAND_S = 2.0, 2.0
SPEED = 0.5  # m/s while driving
START_X = -0.5  # base_link x at the start
CAMERA_MOUNT = (0.1, 0.0, 0.6)  # base_link -> camera_link, looking left (yaw +90°)
THERMAL_MOUNT = (0.1, 0.0, 0.7)
FACE_CENTRE = (0.0, WALL_Y, 0.95)  # the face's centre in map
FACE_HEIGHT_M = 0.21
PHOTO_FACE = (223.0, 113.0, 93.0)  # the face in the astronaut photo: u, v, height (px)
QR_CENTRE = (-0.05, WALL_Y, 0.45)
QR_SIZE_M = 0.25
QR_TEXT = "ROOM-7 VICTIM"
HOLE_CENTRE = (0.4, WALL_Y, 0.35)
HOLE_SIZE_M = 0.25
HOLE_DEPTH_M = 0.4
BOX_Y = 1.0  # the box's front face
BOX_SIZE_M = 0.2
BOX_Z = (0.2, 0.45)
BOX_START_X = 0.7  # left edge while the robot drives
BOX_SPEED = 0.2  # m/s while the robot stands
TEXEL_M = 0.003
WALL_X = (-2.5, 3.0)
WALL_Z = (0.0, 2.0)
STANDARD_ENCODINGS = {
    "ros1": ("rgb8", "16UC1", "16UC1"),
    "sqlite3": ("bgr8", "32FC1", "mono16"),
    "mcap": ("jpeg", "compressedDepth", "mono16"),
}


@dataclass(frozen=True)
class Truth:
    """Where things are in map (what a replay must find), and the recording's timing."""

    face: tuple[float, float, float] = FACE_CENTRE
    qr: tuple[float, float, float] = QR_CENTRE
    qr_text: str = QR_TEXT
    hole: tuple[float, float, float] = HOLE_CENTRE
    t0: float = T0
    drive_s: float = DRIVE_S
    stand_s: float = STAND_S
    frames: int = 0
    box_x: tuple[float, float] = (BOX_START_X, BOX_START_X + BOX_SPEED * STAND_S)
    topics: dict[str, str] = field(default_factory=dict)


def robot_x(t: float) -> float:
    """base_link's x at ``t`` seconds after the start."""
    return START_X + SPEED * min(max(t, 0.0), DRIVE_S)


def box_left_x(t: float) -> float:
    """The box's left edge at ``t``: still while the robot drives, then sliding."""
    return BOX_START_X + BOX_SPEED * max(t - DRIVE_S, 0.0)


def focal(width: int, h_fov_deg: float) -> float:
    return (width / 2.0) / math.tan(math.radians(h_fov_deg) / 2.0)


# ----------------------------------------------------------------------------- the scene


def wall_texture() -> np.ndarray:
    """The wall as seen straight on, ``TEXEL_M`` per texel, row 0 at the top (BGR)."""
    import segno
    import skimage.data

    cols = round((WALL_X[1] - WALL_X[0]) / TEXEL_M)
    rows = round((WALL_Z[1] - WALL_Z[0]) / TEXEL_M)
    rng = np.random.default_rng(7)
    wall = np.full((rows, cols, 3), (150, 165, 175), np.float32)
    wall += rng.normal(0.0, 6.0, (rows, cols, 1)).astype(np.float32)  # plaster
    wall = np.clip(wall, 0, 255).astype(np.uint8)

    def place(image: np.ndarray, centre_x: float, centre_z: float, size_m: tuple[float, float]):
        w = round(size_m[0] / TEXEL_M)
        h = round(size_m[1] / TEXEL_M)
        patch = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
        c0 = round((centre_x - WALL_X[0]) / TEXEL_M - w / 2)
        r0 = round((WALL_Z[1] - centre_z) / TEXEL_M - h / 2)
        wall[r0 : r0 + h, c0 : c0 + w] = patch

    # The poster: 200x200 photo pixels around her face; the face centred on FACE_CENTRE.
    photo = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)
    u, v, face_px = PHOTO_FACE
    crop = photo[round(v) - 100 : round(v) + 100, round(u) - 100 : round(u) + 100]
    metres_per_px = FACE_HEIGHT_M / face_px
    side = 200 * metres_per_px
    place(crop, FACE_CENTRE[0], FACE_CENTRE[2], (side, side))
    # The QR sheet (black on white, segno's quiet zone of 4 modules).
    qr = segno.make_qr(QR_TEXT, error="m")
    matrix = np.array([[0 if dark else 255 for dark in row] for row in qr.matrix], np.uint8)
    matrix = np.pad(matrix, 4, constant_values=255)
    sheet = cv2.resize(matrix, (matrix.shape[1] * 8, matrix.shape[0] * 8),
                       interpolation=cv2.INTER_NEAREST)
    place(cv2.cvtColor(sheet, cv2.COLOR_GRAY2BGR), QR_CENTRE[0], QR_CENTRE[2],
          (QR_SIZE_M, QR_SIZE_M))
    # The hole's opening: dark inside.
    dark = np.full((10, 10, 3), 35, np.uint8)
    place(dark, HOLE_CENTRE[0], HOLE_CENTRE[2], (HOLE_SIZE_M, HOLE_SIZE_M))
    return wall


def _view(cam_x: float, cam_z: float, f: float, width: int, height: int, depth: float):
    """Per-pixel map x and z where each pixel's ray meets the plane ``y = cam_y + depth``."""
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    u = np.arange(width, dtype=np.float64)
    v = np.arange(height, dtype=np.float64)
    xs = cam_x + (u - cx) * depth / f  # optical x = map +x (the camera looks along +y)
    zs = cam_z - (v - cy) * depth / f  # optical y = map -z
    return xs, zs


def render_rgbd(t: float, texture: np.ndarray, rng: np.random.Generator
                ) -> tuple[np.ndarray, np.ndarray]:
    """Colour (BGR) and depth (float32 metres, NaN = no reading) at ``t``."""
    f = focal(WIDTH, H_FOV)
    cam_x = robot_x(t) + CAMERA_MOUNT[0]
    cam_z = CAMERA_MOUNT[2]
    d = WALL_Y - CAMERA_MOUNT[1]
    cx, cy = (WIDTH - 1) / 2.0, (HEIGHT - 1) / 2.0
    a = d / (f * TEXEL_M)
    m = np.array([
        [a, 0.0, (cam_x - WALL_X[0]) / TEXEL_M - cx * a],
        [0.0, a, (WALL_Z[1] - cam_z) / TEXEL_M - cy * a],
    ])
    color = cv2.warpAffine(texture, m, (WIDTH, HEIGHT),
                           flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                           borderValue=(150, 165, 175))
    depth = np.full((HEIGHT, WIDTH), d, np.float32)
    xs, zs = _view(cam_x, cam_z, f, WIDTH, HEIGHT, d)
    half = HOLE_SIZE_M / 2
    in_hole = (np.abs(zs - HOLE_CENTRE[2])[:, None] < half) & (
        np.abs(xs - HOLE_CENTRE[0])[None, :] < half)
    depth[in_hole] = d + HOLE_DEPTH_M
    # The box in front of the wall (its front face at BOX_Y).
    bd = BOX_Y - CAMERA_MOUNT[1]
    bxs, bzs = _view(cam_x, cam_z, f, WIDTH, HEIGHT, bd)
    left = box_left_x(t)
    cols = (bxs >= left) & (bxs < left + BOX_SIZE_M)
    rows = (bzs >= BOX_Z[0]) & (bzs < BOX_Z[1])
    box = rows[:, None] & cols[None, :]
    color[box] = (40, 90, 160)  # brown cardboard
    depth[box] = bd
    # Kinect-like invalid pixels: the projector's shadow left of the box, a
    # band at the left edge, random speckles.
    if cols.any() and rows.any():
        c0 = int(np.argmax(cols))
        shadow = rows[:, None] & (np.arange(WIDTH) >= c0 - 6)[None, :] & (
            np.arange(WIDTH) < c0)[None, :]
        depth[shadow] = np.nan
    depth[:, :8] = np.nan
    depth[rng.random(depth.shape) < 0.01] = np.nan
    return color, depth


def render_thermal(t: float) -> np.ndarray:
    """The thermal image at ``t``: 20 °C, 37 °C at the face (uint16, eq. 4.4)."""
    f = focal(T_WIDTH, T_H_FOV)
    cam_x = robot_x(t) + THERMAL_MOUNT[0]
    xs, zs = _view(cam_x, THERMAL_MOUNT[2], f, T_WIDTH, T_HEIGHT, WALL_Y - THERMAL_MOUNT[1])
    dx = (xs[None, :] - FACE_CENTRE[0]) / 0.08
    dz = (zs[:, None] - FACE_CENTRE[2]) / 0.11
    celsius = np.where(dx * dx + dz * dz <= 1.0, 37.0, 20.0)
    return np.round(celsius * 10.0 + 1000.0).astype(np.uint16)  # eq. 4.4


def occupancy_grid() -> tuple[np.ndarray, float, tuple[float, float]]:
    """The map: free floor, the wall (0.1 m thick) at y = WALL_Y from x = -3 to 3."""
    res, ox, oy = 0.05, -3.0, -1.0
    data = np.zeros((80, 120), np.int8)  # rows: y from -1 to 3, cols: x from -3 to 3
    row = round((WALL_Y - oy) / res)
    data[row : row + 2, :] = 100
    return data, res, (ox, oy)


# ----------------------------------------------------------------------------- writing


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


# optical frame in its camera body frame: z forward = x, x right = -y, y down = -z
OPTICAL_IN_BODY = (-0.5, 0.5, -0.5, 0.5)


def ros1_store():
    """rosbags' ROS 1 Noetic types, with tf2_msgs/TFMessage (which the store lacks)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg(
        "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
    ))
    return store


class _Messages:
    """Builds the messages of one store (ROS 1 or ROS 2 types)."""

    def __init__(self, store, ros1: bool) -> None:
        self.t = store.types
        self.ros1 = ros1
        self.seq = 0

    def time(self, stamp: float):
        sec = int(math.floor(stamp))
        return self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((stamp - sec) * 1e9))

    def header(self, stamp: float, frame: str):
        H = self.t["std_msgs/msg/Header"]
        if self.ros1:
            self.seq += 1
            return H(seq=self.seq, stamp=self.time(stamp), frame_id=frame)
        return H(stamp=self.time(stamp), frame_id=frame)

    def image(self, stamp: float, frame: str, array: np.ndarray, encoding: str):
        step = array.shape[1] * array.dtype.itemsize * (array.shape[2] if array.ndim == 3 else 1)
        return self.t["sensor_msgs/msg/Image"](
            header=self.header(stamp, frame), height=array.shape[0], width=array.shape[1],
            encoding=encoding, is_bigendian=0, step=step,
            data=np.frombuffer(np.ascontiguousarray(array).tobytes(), np.uint8),
        )

    def compressed(self, stamp: float, frame: str, data: bytes, fmt: str):
        return self.t["sensor_msgs/msg/CompressedImage"](
            header=self.header(stamp, frame), format=fmt, data=np.frombuffer(data, np.uint8)
        )

    def camera_info(self, stamp: float, frame: str, width: int, height: int, h_fov: float):
        f = focal(width, h_fov)
        cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
        k = np.array([f, 0, cx, 0, f, cy, 0, 0, 1], np.float64)
        p = np.array([f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0], np.float64)
        r = np.eye(3).reshape(-1)
        roi = self.t["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        fields = dict(
            header=self.header(stamp, frame), height=height, width=width,
            distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi,
        )
        if self.ros1:
            fields.update(D=np.zeros(5), K=k, R=r, P=p)
        else:
            fields.update(d=np.zeros(5), k=k, r=r, p=p)
        return self.t["sensor_msgs/msg/CameraInfo"](**fields)

    def tf(self, items: list[tuple[float, str, str, tuple, tuple]]):
        t = self.t
        out = []
        for stamp, parent, child, xyz, q in items:
            out.append(t["geometry_msgs/msg/TransformStamped"](
                header=self.header(stamp, parent), child_frame_id=child,
                transform=t["geometry_msgs/msg/Transform"](
                    translation=t["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
                    rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            ))
        return t["tf2_msgs/msg/TFMessage"](transforms=out)

    def grid(self, stamp: float):
        t = self.t
        data, res, (ox, oy) = occupancy_grid()
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=ox, y=oy, z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        info = t["nav_msgs/msg/MapMetaData"](
            map_load_time=self.time(stamp), resolution=res, width=data.shape[1],
            height=data.shape[0], origin=pose,
        )
        return t["nav_msgs/msg/OccupancyGrid"](
            header=self.header(stamp, "map"), info=info, data=data.reshape(-1)
        )


def write_recording(
    path: str | Path,
    storage: str = "ros1",
    *,
    bad_encoding_every: int | None = None,
    tf_delay_s: float = 0.0,
    duration_s: float | None = None,
    log_offset_s: float = 0.0,
    thermal_rate_hz: float | None = None,
    mutate: Callable[[str, int, object], object] | None = None,
) -> Truth:
    """Write one synthetic recording.

    Args:
        path: A ``.bag`` file (``ros1``) or a bag folder to create (``sqlite3``, ``mcap``).
        storage: ``ros1``, ``sqlite3`` or ``mcap``.
        bad_encoding_every: Every n-th colour image gets the encoding ``yuv422``
            (a raw colour topic; for mcap the jpeg format becomes ``bmp``).
        tf_delay_s: /tf starts this late (the frames before have no pose).
        duration_s: Shorter than the full drive + stand.
        log_offset_s: The log times are the header stamps plus this (a recorder
            whose clock differs from the robot's, or sim time).
        thermal_rate_hz: The thermal camera's own rate; None: one thermal frame
            20 ms after each RGB-D frame (RATE_HZ).
        mutate: ``mutate(key, n, message)`` -> the message written instead (a broken
            one); ``key`` is ``color``, ``info``, ``tf``, ... and ``n`` counts its messages.

    Returns:
        Where things are and what was written.
    """
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    ros1 = storage == "ros1"
    store = ros1_store() if ros1 else get_typestore(Stores.ROS2_HUMBLE)
    msgs = _Messages(store, ros1)
    color_enc, depth_enc, thermal_enc = STANDARD_ENCODINGS[storage]
    if ros1:
        topics = {
            "color": "/camera/rgb/image_color",
            "depth": "/camera/depth_registered/image_raw",
            "info": "/camera/rgb/camera_info",
        }
        optical = "camera_rgb_optical_frame"
    else:
        topics = {
            "color": "/camera/color/image_raw"
            + ("/compressed" if color_enc == "jpeg" else ""),
            "depth": "/camera/aligned_depth_to_color/image_raw"
            + ("/compressedDepth" if depth_enc == "compressedDepth" else ""),
            "info": "/camera/color/camera_info",
        }
        optical = "camera_color_optical_frame"
    topics.update(thermal="/thermal/image_raw", thermal_info="/thermal/camera_info",
                  tf="/tf", tf_static="/tf_static", map="/map")
    image_t = "sensor_msgs/msg/Image"
    ctypes = {
        "color": "sensor_msgs/msg/CompressedImage" if color_enc == "jpeg" else image_t,
        "depth": "sensor_msgs/msg/CompressedImage" if depth_enc == "compressedDepth" else image_t,
        "info": "sensor_msgs/msg/CameraInfo",
        "thermal": image_t,
        "thermal_info": "sensor_msgs/msg/CameraInfo",
        "tf": "tf2_msgs/msg/TFMessage",
        "tf_static": "tf2_msgs/msg/TFMessage",
        "map": "nav_msgs/msg/OccupancyGrid",
    }
    total = duration_s if duration_s is not None else DRIVE_S + STAND_S
    texture = wall_texture()
    rng = np.random.default_rng(3)
    events: list[tuple[int, str, object]] = []  # (log ns, key, message)

    seen: dict[str, int] = {}

    def at(stamp: float, key: str, message: object, offset_ns: int = 0) -> None:
        if mutate is not None:
            seen[key] = seen.get(key, -1) + 1
            message = mutate(key, seen[key], message)
        events.append((round((stamp + log_offset_s) * 1e9) + offset_ns, key, message))

    yaw90 = _quat_yaw(math.pi / 2)
    at(T0, "tf_static", msgs.tf([
        (T0, "base_link", "camera_link", CAMERA_MOUNT, yaw90),
        (T0, "camera_link", optical, (0.0, 0.0, 0.0), OPTICAL_IN_BODY),
        (T0, "base_link", "thermal_link", THERMAL_MOUNT, yaw90),
        (T0, "thermal_link", "thermal_optical_frame", (0.0, 0.0, 0.0), OPTICAL_IN_BODY),
    ]))
    at(T0, "map", msgs.grid(T0))
    n_tf = int(round(total * TF_RATE_HZ))
    for i in range(n_tf + 1):
        t = i / TF_RATE_HZ
        if t < tf_delay_s:
            continue
        at(T0 + t, "tf", msgs.tf([(T0 + t, "map", "base_link", (robot_x(t), 0.0, 0.0),
                                   (0.0, 0.0, 0.0, 1.0))]))
    n_frames = int(round(total * RATE_HZ))
    for k in range(n_frames):
        t = (k + 0.5) / RATE_HZ
        stamp = T0 + t
        color, depth = render_rgbd(t, texture, rng)
        at(stamp, "info", msgs.camera_info(stamp, optical, WIDTH, HEIGHT, H_FOV), -1_000_000)
        bad = bad_encoding_every is not None and k % bad_encoding_every == bad_encoding_every - 1
        if color_enc == "jpeg":
            ok, jpg = cv2.imencode(".jpg", color, [cv2.IMWRITE_JPEG_QUALITY, 92])
            fmt = "bmp" if bad else "rgb8; jpeg compressed bgr8"
            data = jpg.tobytes() if not bad else b"BM" + jpg.tobytes()[2:]
            at(stamp, "color", msgs.compressed(stamp, optical, data, fmt))
        else:
            img = cv2.cvtColor(color, cv2.COLOR_BGR2RGB) if color_enc == "rgb8" else color
            enc = "yuv422" if bad else color_enc
            at(stamp, "color", msgs.image(stamp, optical, img, enc))
        if depth_enc == "32FC1":
            at(stamp, "depth", msgs.image(stamp, optical, depth, "32FC1"))
        else:
            mm = np.nan_to_num(np.round(depth * 1000.0), nan=0.0).astype(np.uint16)
            if depth_enc == "16UC1":
                at(stamp, "depth", msgs.image(stamp, optical, mm, "16UC1"))
            else:  # compressed_depth_image_transport: ConfigHeader + png
                ok, png = cv2.imencode(".png", mm)
                header = np.array([0], "<i4").tobytes() + np.array([0.0, 0.0], "<f4").tobytes()
                at(stamp, "depth", msgs.compressed(stamp, optical, header + png.tobytes(),
                                                   "16UC1; compressedDepth"))
        if thermal_rate_hz is None:
            t_stamp = stamp + 0.02  # the thermal camera runs on its own clock
            at(t_stamp, "thermal_info",
               msgs.camera_info(t_stamp, "thermal_optical_frame", T_WIDTH, T_HEIGHT, T_H_FOV),
               -1_000_000)
            at(t_stamp, "thermal", msgs.image(t_stamp, "thermal_optical_frame",
                                              render_thermal(t + 0.02), thermal_enc))
    for k in range(int(round(total * thermal_rate_hz)) if thermal_rate_hz else 0):
        t = (k + 0.5) / thermal_rate_hz + 0.02
        t_stamp = T0 + t
        at(t_stamp, "thermal_info",
           msgs.camera_info(t_stamp, "thermal_optical_frame", T_WIDTH, T_HEIGHT, T_H_FOV),
           -1_000_000)
        at(t_stamp, "thermal", msgs.image(t_stamp, "thermal_optical_frame",
                                          render_thermal(t), thermal_enc))
    events.sort(key=lambda e: e[0])
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        path.unlink(missing_ok=True)
        with Writer1(path) as writer:  # the connection headers `rosbag record` writes
            conns = {k: writer.add_connection(
                topics[k], ctypes[k], typestore=store, callerid=CALLERIDS[k],
                latching=int(topics[k] in LATCHED_TOPICS)) for k in ctypes}
            for ns, key, msg in events:
                writer.write(conns[key], ns, store.serialize_ros1(msg, ctypes[key]))
    else:
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        with Writer2(path, version=9, storage_plugin=plugin) as writer:
            conns = {k: writer.add_connection(
                topics[k], ctypes[k], typestore=store,
                offered_qos_profiles=latched_qos(LATCHED_TOPICS[topics[k]])
                if topics[k] in LATCHED_TOPICS else ())
                for k in ctypes}
            for ns, key, msg in events:
                writer.write(conns[key], ns, store.serialize_cdr(msg, ctypes[key]))
    return Truth(frames=n_frames, topics=topics)
