"""The RIHS01 type hashes of ROS 2 messages as rosidl's own generator computes them.

Writes ``tests/bus/data/rosidl_type_hashes.json``, the reference the type hasher of
``victimfusion.bus.rmw_zenoh`` is tested against (tests/bus/test_type_hashes.py).
Each ``.msg`` goes through rosidl's code exactly as a ROS 2 build does it:
``rosidl_adapter`` converts it to ``.idl`` (where ``char`` becomes ``uint8`` and
``byte`` ``octet``), ``rosidl_parser`` parses that, and
``rosidl_generator_type_description.generate_type_hash`` writes the type
description and its hash, one package after the other (a package's
descriptions are the includes of the next).

Needs the sources (git trees of ros2/rosidl, rcl_interfaces, common_interfaces,
geometry2 and test_interface_files, branch ``jazzy``) and a Python with
``lark`` and ``empy<4`` (rosidl's dependencies; not victimfusion's)::

    python scripts/rosidl_type_hashes.py --sources /tmp/rosidl_src \\
        --commits rosidl=1d92ce3... common_interfaces=5283bd9... [...]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

# the packages in build order; (source tree, package folder, the package name it builds as)
PACKAGES = [
    ("rcl_interfaces", "builtin_interfaces", "builtin_interfaces"),
    ("common_interfaces", "std_msgs", "std_msgs"),
    ("common_interfaces", "geometry_msgs", "geometry_msgs"),
    ("common_interfaces", "sensor_msgs", "sensor_msgs"),
    ("common_interfaces", "nav_msgs", "nav_msgs"),
    ("common_interfaces", "visualization_msgs", "visualization_msgs"),
    ("geometry2", "tf2_msgs", "tf2_msgs"),
    # rcl_interfaces' test_msgs is built from test_interface_files' messages
    ("test_interface_files", ".", "test_msgs"),
]

# the types whose hashes are kept: every primitive (test_msgs), and what victimfusion uses
WANTED = [
    "test_msgs/msg/BasicTypes", "test_msgs/msg/Arrays", "test_msgs/msg/BoundedSequences",
    "test_msgs/msg/UnboundedSequences", "test_msgs/msg/BoundedPlainSequences",
    "test_msgs/msg/Strings", "test_msgs/msg/WStrings", "test_msgs/msg/Defaults",
    "test_msgs/msg/Constants", "test_msgs/msg/Empty", "test_msgs/msg/Nested",
    "test_msgs/msg/MultiNested",
    "std_msgs/msg/Char", "std_msgs/msg/Byte", "std_msgs/msg/String", "std_msgs/msg/Header",
    "std_msgs/msg/Empty", "std_msgs/msg/ByteMultiArray",
    "builtin_interfaces/msg/Time",
    "sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/CameraInfo",
    "nav_msgs/msg/OccupancyGrid", "tf2_msgs/msg/TFMessage",
    "visualization_msgs/msg/MarkerArray", "geometry_msgs/msg/PoseWithCovarianceStamped",
]


def generate(sources: Path, work: Path) -> tuple[dict[str, str], dict[str, str]]:
    """The hashes and the ``.msg`` texts of :data:`WANTED` (rosidl's generator's output)."""
    sys.path[:0] = [str(sources / "rosidl" / p) for p in (
        "rosidl_adapter", "rosidl_parser", "rosidl_generator_type_description", "rosidl_cli",
        "rosidl_pycommon")]
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    hashes: dict[str, str] = {}
    texts: dict[str, str] = {}
    outputs: dict[str, Path] = {}
    for tree, folder, name in PACKAGES:
        package_dir = (sources / tree / folder).resolve()
        idl_root = work / "idl" / name
        (idl_root / "msg").mkdir(parents=True)
        tuples = []
        for msg in sorted((package_dir / "msg").glob("*.msg")):
            convert_msg_to_idl(package_dir, name, msg.relative_to(package_dir),
                               idl_root / "msg")
            tuples.append(f"{idl_root}:msg/{msg.stem}.idl")
            texts[f"{name}/msg/{msg.stem}"] = msg.read_text()
        outputs[name] = work / "json" / name
        args = work / f"{name}.json"
        args.write_text(json.dumps({
            "package_name": name, "output_dir": str(outputs[name]), "idl_tuples": tuples,
            "include_paths": [f"{p}:{d}" for p, d in outputs.items() if p != name]}))
        for written in generate_type_hash(str(args)):
            data = json.loads(Path(written).read_text())
            for entry in data["type_hashes"]:
                hashes.setdefault(entry["type_name"], entry["hash_string"])
    return hashes, texts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sources", type=Path, required=True,
                        help="a folder holding the five source trees by repository name")
    parser.add_argument("--commits", nargs="*", default=[],
                        help="repository=commit of each tree (written as the provenance)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1]
                        / "tests" / "bus" / "data" / "rosidl_type_hashes.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        hashes, texts = generate(args.sources, Path(tmp))
    missing = [t for t in WANTED if t not in hashes]
    if missing:
        raise SystemExit(f"rosidl's generator gave no hash for {missing}")
    commits = dict(c.split("=", 1) for c in args.commits)
    test_pkgs = {"test_msgs"}
    doc = {
        "about": "RIHS01 hashes computed by rosidl's own generator "
                 "(rosidl_adapter msg->idl, rosidl_parser, rosidl_generator_type_description."
                 "generate_type_hash) from the ROS 2 Jazzy sources below, by "
                 "scripts/rosidl_type_hashes.py; test_msgs is rcl_interfaces' package built "
                 "from test_interface_files' messages",
        "sources": {repo: {"url": f"https://github.com/ros2/{repo}", "branch": "jazzy",
                           "commit": commits.get(repo, "")}
                    for repo in ("rosidl", "rcl_interfaces", "common_interfaces", "geometry2",
                                 "test_interface_files")},
        "hashes": {t: hashes[t] for t in WANTED},
        # the test registers these with rosbags (they are not in its Jazzy type store)
        "definitions": {t: texts[t] for t in sorted(texts)
                        if t.split("/")[0] in test_pkgs},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, sort_keys=False) + "\n")
    print(f"{args.out}: {len(doc['hashes'])} hashes")


if __name__ == "__main__":
    main()
