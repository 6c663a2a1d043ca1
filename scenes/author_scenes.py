"""Regenerate the 30 protocol scene files from the table below (deterministic).

    .venv/bin/python scenes/author_scenes.py            # rewrites scenes/*.yaml
    .venv/bin/photohoi-bench validate scenes/           # then check them

The committed YAML files are the source of truth; this script records how they were made. Each
scene lists its objects (library id, optional colour and scale) and its instructions with their
ground-truth tasks. Positions come from seeded rejection sampling of non-overlapping footprints
(each object's xy convex hull, grown by ``FOOTPRINT_MARGIN``) in the part of the table that the
camera sees; heights put every object's lowest point exactly on the table top.
"""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from photohoi_bench.objects import build_object
from photohoi_bench.recover.scene_files import SCENE_FORMAT

TABLE = {"id": "table", "center_xy": [0.0, 0.0], "size": [1.2, 0.8], "top_height": 0.75, "thickness": 0.04}
# Objects are laid out in the region the camera sees well, leaving room at the table's edge.
LAYOUT_X = (-0.38, 0.38)
LAYOUT_Y = (-0.22, 0.24)
FOOTPRINT_MARGIN = 0.035  # m of free space around each object, so that a hand fits between them
MAX_TRIES = 4000

# scene id: (description, objects [(object id, colour, scale)], instructions [(text, action, interaction, relation, goal)])
# Instance ids are "<object>-<n>" in the order objects of that kind appear.
SCENES: dict[str, tuple[str, list[tuple], list[tuple]]] = {
    "kitchen-01": ("fruit and a mug on a kitchen table", [("banana", "yellow", 1.0), ("plate", "white", 1.0), ("mug", "red", 1.0), ("apple", "red", 1.0)], [
        ("I am hungry, put the banana on the plate", "place", "banana-1", "on", "plate-1"),
        ("Put the apple next to the mug", "place", "apple-1", "next_to", "mug-1"),
        ("Pick up the mug", "pick_up", "mug-1", "lifted", None)]),
    "kitchen-02": ("an apple, an orange and a knife around a bowl", [("apple", "green", 1.0), ("bowl", "blue", 1.0), ("orange", "orange", 1.0), ("knife", "silver", 1.0)], [
        ("Put the apple in the bowl", "place", "apple-1", "in", "bowl-1"),
        ("Move the orange to the left of the bowl", "place", "orange-1", "left_of", "bowl-1"),
        ("Pick up the knife", "pick_up", "knife-1", "lifted", None)]),
    "kitchen-03": ("a red mug, a white cup, a spoon and a plate", [("mug", "red", 1.0), ("cup", "white", 1.0), ("spoon", "silver", 1.0), ("plate", "white", 1.0)], [
        ("Put the spoon in the red mug", "place", "spoon-1", "in", "mug-1"),
        ("Place the cup on the plate", "place", "cup-1", "on", "plate-1"),
        ("Move the mug to the right of the plate", "place", "mug-1", "right_of", "plate-1")]),
    "kitchen-04": ("drinks and a tray", [("bottle", "green", 1.0), ("cup", "blue", 1.0), ("tray", "brown", 1.0), ("can", "red", 1.0)], [
        ("I'm thirsty, put the bottle on the tray", "place", "bottle-1", "on", "tray-1"),
        ("Put the can next to the cup", "place", "can-1", "next_to", "cup-1"),
        ("Lift the bottle", "pick_up", "bottle-1", "lifted", None)]),
    "kitchen-05": ("a can, a bowl, a spatula and a plate", [("can", "silver", 1.0), ("bowl", "white", 1.0), ("spatula", "black", 1.0), ("plate", "white", 1.0)], [
        ("Put the can in front of the bowl", "place", "can-1", "in_front_of", "bowl-1"),
        ("Put the spatula on the plate", "place", "spatula-1", "on", "plate-1"),
        ("Pick up the can", "pick_up", "can-1", "lifted", None)]),
    "breakfast-06": ("breakfast: cereal, a bowl, a spoon, a mug and a banana", [("cereal_box", "yellow", 1.0), ("bowl", "white", 1.0), ("spoon", "silver", 1.0), ("mug", "blue", 1.0), ("banana", "yellow", 1.0)], [
        ("Push the cereal box behind the bowl", "push", "cereal_box-1", "behind", "bowl-1"),
        ("Put the spoon in the bowl", "place", "spoon-1", "in", "bowl-1"),
        ("Put the banana next to the cereal box", "place", "banana-1", "next_to", "cereal_box-1")]),
    "desk-07": ("a desk with a marker, a remote, a mug and a toy block", [("marker", "black", 1.0), ("remote", "black", 1.0), ("mug", "white", 1.0), ("block", "red", 1.0)], [
        ("Put the marker in the mug", "place", "marker-1", "in", "mug-1"),
        ("Put the remote in front of the mug", "place", "remote-1", "in_front_of", "mug-1"),
        ("Pick up the block", "pick_up", "block-1", "lifted", None)]),
    "desk-08": ("a remote, a tray, a sponge and a block", [("remote", "grey", 1.0), ("tray", "brown", 1.0), ("sponge", "yellow", 1.0), ("block", "green", 1.0)], [
        ("Put the remote on the tray", "place", "remote-1", "on", "tray-1"),
        ("Push the block to the right of the tray", "push", "block-1", "right_of", "tray-1"),
        ("Put the sponge next to the remote", "place", "sponge-1", "next_to", "remote-1")]),
    "sink-09": ("by the sink: a sponge, a bowl, a plate and a bin", [("sponge", "green", 1.0), ("bowl", "white", 1.0), ("plate", "white", 1.0), ("bin", "grey", 1.0)], [
        ("Put the sponge in the bin", "place", "sponge-1", "in", "bin-1"),
        ("Put the bowl on the plate", "place", "bowl-1", "on", "plate-1"),
        ("Push the bin behind the plate", "push", "bin-1", "behind", "plate-1")]),
    "pantry-10": ("pantry items on a tray", [("jar", "orange", 1.0), ("can", "red", 1.0), ("cereal_box", "blue", 1.0), ("tray", "brown", 1.0)], [
        ("Put the jar on the tray", "place", "jar-1", "on", "tray-1"),
        ("Put the can to the left of the jar", "place", "can-1", "left_of", "jar-1"),
        ("Push the cereal box to the right of the tray", "push", "cereal_box-1", "right_of", "tray-1")]),
    "pantry-11": ("a jar, a bin, a bottle and an apple", [("jar", "red", 1.0), ("bin", "blue", 1.0), ("bottle", "white", 1.0), ("apple", "red", 1.0)], [
        ("Put the jar in the bin", "place", "jar-1", "in", "bin-1"),
        ("Place the apple behind the bottle", "place", "apple-1", "behind", "bottle-1"),
        ("Pick up the jar", "pick_up", "jar-1", "lifted", None)]),
    "fruit-12": ("a fruit bowl and a plate", [("orange", "orange", 1.0), ("banana", "yellow", 1.0), ("apple", "red", 1.0), ("bowl", "white", 1.0), ("plate", "white", 1.0)], [
        ("Put the orange in the bowl", "place", "orange-1", "in", "bowl-1"),
        ("Put the banana on the plate", "place", "banana-1", "on", "plate-1"),
        ("Put the apple to the right of the bowl", "place", "apple-1", "right_of", "bowl-1")]),
    "fruit-13": ("an orange, a tray, a mug and a knife", [("orange", "orange", 1.0), ("tray", "black", 1.0), ("mug", "green", 1.0), ("knife", "silver", 1.0)], [
        ("Put the orange on the tray", "place", "orange-1", "on", "tray-1"),
        ("Put the knife next to the mug", "place", "knife-1", "next_to", "mug-1"),
        ("Pick up the orange", "pick_up", "orange-1", "lifted", None)]),
    "cutlery-14": ("cutlery with a plate, a bowl and a cup", [("knife", "silver", 1.0), ("spoon", "silver", 1.0), ("plate", "white", 1.0), ("bowl", "blue", 1.0), ("cup", "red", 1.0)], [
        ("Put the knife on the plate", "place", "knife-1", "on", "plate-1"),
        ("Put the spoon in the cup", "place", "spoon-1", "in", "cup-1"),
        ("Move the bowl behind the plate", "place", "bowl-1", "behind", "plate-1")]),
    "cutlery-15": ("kitchen tools, a bin, a tray and a can", [("spatula", "black", 1.0), ("spoon", "silver", 1.0), ("bin", "white", 1.0), ("tray", "brown", 1.0), ("can", "green", 1.0)], [
        ("Put the spatula in the bin", "place", "spatula-1", "in", "bin-1"),
        ("Put the spoon on the tray", "place", "spoon-1", "on", "tray-1"),
        ("Lift the spatula", "pick_up", "spatula-1", "lifted", None)]),
    "dish-16": ("a plate, a tray, a cup and a sponge", [("plate", "white", 1.0), ("tray", "brown", 1.0), ("cup", "white", 1.0), ("sponge", "yellow", 1.0)], [
        ("Put the plate on the tray", "place", "plate-1", "on", "tray-1"),
        ("Put the sponge in front of the cup", "place", "sponge-1", "in_front_of", "cup-1"),
        ("Put the cup on the plate", "place", "cup-1", "on", "plate-1")]),
    "dish-17": ("a plate, a bin, a bowl and a mug", [("plate", "blue", 1.0), ("bin", "grey", 1.0), ("bowl", "white", 1.0), ("mug", "red", 1.0)], [
        ("Put the plate next to the bin", "place", "plate-1", "next_to", "bin-1"),
        ("Put the mug in the bin", "place", "mug-1", "in", "bin-1"),
        ("Push the bowl to the left of the plate", "push", "bowl-1", "left_of", "plate-1")]),
    "tray-18": ("a tray, a cereal box, a block and a bottle", [("tray", "black", 1.0), ("cereal_box", "red", 1.0), ("block", "blue", 1.0), ("bottle", "blue", 1.0)], [
        ("Push the tray next to the cereal box", "push", "tray-1", "next_to", "cereal_box-1"),
        ("Put the block on the tray", "place", "block-1", "on", "tray-1"),
        ("Put the bottle behind the tray", "place", "bottle-1", "behind", "tray-1")]),
    "tray-19": ("a tray, a bin, a plate and a marker", [("tray", "brown", 1.0), ("bin", "blue", 1.0), ("plate", "white", 1.0), ("marker", "red", 1.0)], [
        ("Push the tray to the left of the bin", "push", "tray-1", "left_of", "bin-1"),
        ("Put the marker on the plate", "place", "marker-1", "on", "plate-1"),
        ("Put the marker in the bin", "place", "marker-1", "in", "bin-1")]),
    "bin-20": ("a bin, a cereal box, a sponge and a remote", [("bin", "grey", 1.0), ("cereal_box", "yellow", 1.0), ("sponge", "pink", 1.0), ("remote", "black", 1.0)], [
        ("Push the bin to the right of the cereal box", "push", "bin-1", "right_of", "cereal_box-1"),
        ("Put the sponge in the bin", "place", "sponge-1", "in", "bin-1"),
        ("Put the remote in front of the bin", "place", "remote-1", "in_front_of", "bin-1")]),
    "bin-21": ("a bin, a block, a jar and a cup", [("bin", "white", 1.0), ("block", "yellow", 1.0), ("jar", "red", 1.0), ("cup", "green", 1.0)], [
        ("Push the bin behind the jar", "push", "bin-1", "behind", "jar-1"),
        ("Put the block in the bin", "place", "block-1", "in", "bin-1"),
        ("Put the cup to the left of the jar", "place", "cup-1", "left_of", "jar-1")]),
    "box-22": ("a cereal box, a bowl, a plate and an apple", [("cereal_box", "blue", 1.0), ("bowl", "white", 1.0), ("plate", "white", 1.0), ("apple", "green", 1.0)], [
        ("Push the cereal box to the left of the plate", "push", "cereal_box-1", "left_of", "plate-1"),
        ("I want a snack, put the apple on the plate", "place", "apple-1", "on", "plate-1"),
        ("Put the bowl in front of the cereal box", "place", "bowl-1", "in_front_of", "cereal_box-1")]),
    "bottles-23": ("two bottles, a cup and a tray", [("bottle", "green", 1.0), ("bottle", "blue", 1.1), ("cup", "white", 1.0), ("tray", "brown", 1.0)], [
        ("Put the green bottle next to the cup", "place", "bottle-1", "next_to", "cup-1"),
        ("Put the blue bottle on the tray", "place", "bottle-2", "on", "tray-1"),
        ("Pick up the cup", "pick_up", "cup-1", "lifted", None)]),
    "mugs-24": ("two mugs, a plate, a spoon and a marker", [("mug", "red", 1.0), ("mug", "blue", 1.15), ("plate", "white", 1.0), ("spoon", "silver", 1.0), ("marker", "black", 1.0)], [
        ("Put the blue mug on the plate", "place", "mug-2", "on", "plate-1"),
        ("Put the spoon in the red mug", "place", "spoon-1", "in", "mug-1"),
        ("Put the marker behind the bigger mug", "place", "marker-1", "behind", "mug-2")]),
    "cans-25": ("two cans, a bowl, a tray and a sponge", [("can", "red", 1.0), ("can", "silver", 1.0), ("bowl", "white", 1.0), ("tray", "brown", 1.0), ("sponge", "yellow", 1.0)], [
        ("Put the red can on the tray", "place", "can-1", "on", "tray-1"),
        ("Put the silver can next to the bowl", "place", "can-2", "next_to", "bowl-1"),
        ("Put the sponge in the bowl", "place", "sponge-1", "in", "bowl-1")]),
    "jar-26": ("a spoon, a jar, a mug and a cup", [("spoon", "silver", 1.0), ("jar", "orange", 1.0), ("mug", "white", 1.0), ("cup", "blue", 1.0)], [
        ("Put the spoon next to the jar", "place", "spoon-1", "next_to", "jar-1"),
        ("Put the jar to the right of the mug", "place", "jar-1", "right_of", "mug-1"),
        ("Lift the cup", "pick_up", "cup-1", "lifted", None)]),
    "desk-27": ("a marker, a remote, a cup and a bin", [("marker", "blue", 1.0), ("remote", "black", 1.0), ("cup", "white", 1.0), ("bin", "grey", 1.0)], [
        ("Put the marker in the cup", "place", "marker-1", "in", "cup-1"),
        ("Put the remote in the bin", "place", "remote-1", "in", "bin-1"),
        ("Pick up the marker", "pick_up", "marker-1", "lifted", None)]),
    "sink-28": ("a sponge, a plate, a spatula, a knife and a bowl", [("sponge", "green", 1.0), ("plate", "white", 1.0), ("spatula", "black", 1.0), ("knife", "silver", 1.0), ("bowl", "white", 1.0)], [
        ("Put the sponge on the plate", "place", "sponge-1", "on", "plate-1"),
        ("Put the spatula to the right of the bowl", "place", "spatula-1", "right_of", "bowl-1"),
        ("Pick up the knife", "pick_up", "knife-1", "lifted", None)]),
    "blocks-29": ("three toy blocks, a tray and a bowl", [("block", "red", 1.0), ("block", "blue", 1.0), ("block", "green", 1.0), ("tray", "brown", 1.0), ("bowl", "white", 1.0)], [
        ("Put the red block on the tray", "place", "block-1", "on", "tray-1"),
        ("Put the blue block in the bowl", "place", "block-2", "in", "bowl-1"),
        ("Push the green block to the left of the tray", "push", "block-3", "left_of", "tray-1")]),
    "living-30": ("a remote, fruit, a tray, a jar and a bottle", [("remote", "black", 1.0), ("banana", "yellow", 1.0), ("orange", "orange", 1.0), ("tray", "black", 1.0), ("jar", "red", 1.0), ("bottle", "green", 1.0)], [
        ("Put the remote next to the bottle", "place", "remote-1", "next_to", "bottle-1"),
        ("Put the banana on the tray", "place", "banana-1", "on", "tray-1"),
        ("Put the jar behind the orange", "place", "jar-1", "behind", "orange-1")]),
}


def _footprint(object_id: str, scale: float) -> np.ndarray:
    """(K, 2) convex hull of the object's xy projection, canonical frame."""
    verts = build_object(object_id).mesh.vertices[:, :2] * scale
    return verts[ConvexHull(verts).vertices]


def _polygons_overlap(a: np.ndarray, b: np.ndarray, margin: float) -> bool:
    """Separating-axis test of two convex polygons, each grown by ``margin``."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        for n in normals:
            pa, pb = a @ n, b @ n
            if pa.max() + margin < pb.min() or pb.max() + margin < pa.min():
                return False
    return True


def _layout(scene_id: str, objects: list[tuple]) -> list[tuple[np.ndarray, float]]:
    seed = int(hashlib.sha256(scene_id.encode()).hexdigest()[:8], 16)
    rng = np.random.default_rng(seed)
    # Largest objects first: they are the hardest to fit.
    order = sorted(range(len(objects)), key=lambda i: -np.ptp(_footprint(objects[i][0], objects[i][2]), axis=0).prod())
    placed: dict[int, tuple[np.ndarray, float, np.ndarray]] = {}
    for i in order:
        object_id, _, scale = objects[i]
        local = _footprint(object_id, scale)
        for _ in range(MAX_TRIES):
            yaw = float(rng.uniform(-180, 180))
            xy = np.array([rng.uniform(*LAYOUT_X), rng.uniform(*LAYOUT_Y)])
            rot = Rotation.from_euler("z", yaw, degrees=True).as_matrix()[:2, :2]
            world = local @ rot.T + xy
            if world[:, 0].min() < LAYOUT_X[0] - 0.1 or world[:, 0].max() > LAYOUT_X[1] + 0.1:
                continue
            if world[:, 1].min() < LAYOUT_Y[0] - 0.1 or world[:, 1].max() > LAYOUT_Y[1] + 0.1:
                continue
            if all(not _polygons_overlap(world, other, FOOTPRINT_MARGIN) for _, _, other in placed.values()):
                placed[i] = (xy, yaw, world)
                break
        else:
            raise RuntimeError(f"{scene_id}: could not place {object_id} without overlap in {MAX_TRIES} tries")
    return [(placed[i][0], placed[i][1]) for i in range(len(objects))]


def author_scene(scene_id: str) -> dict:
    description, objects, instructions = SCENES[scene_id]
    counts: dict[str, int] = {}
    entries = []
    for (object_id, color, scale), (xy, yaw) in zip(objects, _layout(scene_id, objects)):
        counts[object_id] = counts.get(object_id, 0) + 1
        # Library objects rest on z = 0 in their canonical frame: z = table top puts them on it.
        entry = {"id": f"{object_id}-{counts[object_id]}", "object": object_id,
                 "position": [round(float(xy[0]), 4), round(float(xy[1]), 4), TABLE["top_height"]],
                 "yaw_deg": round(yaw, 1), "color": color}
        if scale != 1.0:
            entry["scale"] = scale
        entries.append(entry)
    rng = np.random.default_rng(int(hashlib.sha256(scene_id.encode()).hexdigest()[8:16], 16))
    eye = [round(float(rng.uniform(-0.15, 0.15)), 3), round(float(rng.uniform(-0.95, -0.8)), 3), round(float(rng.uniform(1.3, 1.45)), 3)]
    ins = []
    for k, (text, action, interaction, relation, goal) in enumerate(instructions, start=1):
        task = {"action": action, "interaction": interaction, "relation": relation}
        if goal is not None:
            task["goal"] = goal
        ins.append({"id": f"i{k}", "text": text, "task": task})
    return {"format": SCENE_FORMAT, "scene_id": scene_id, "description": description, "support": TABLE,
            "camera": {"eye": eye, "target": [0.0, 0.02, TABLE["top_height"]], "fov_y_deg": 55.0, "width": 640, "height": 480},
            "objects": entries, "instructions": ins}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent))
    args = parser.parse_args()
    for scene_id in SCENES:
        path = Path(args.out) / f"{scene_id}.yaml"
        header = f"# Protocol scene {scene_id} (format {SCENE_FORMAT}; see scenes/README.md). Made by scenes/author_scenes.py.\n"
        path.write_text(header + yaml.safe_dump(author_scene(scene_id), sort_keys=False, default_flow_style=None, width=120))


if __name__ == "__main__":
    main()
