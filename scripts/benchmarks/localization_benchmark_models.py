#!/usr/bin/env python3
"""The models of scripts/benchmarks/localization_benchmark.sh: several posed scenes in one world.

Each --scene NAME=GT_MODEL[,POINTS_MODEL][:QUERY,QUERY...] (COLMAP text models) is moved by
its own offset (1000 m apart along x, so that a pose computed from another scene's points is
wrong by hundreds of metres, never by a little), its image names are prefixed with "NAME/", and
its cameras and images are renumbered. Writes, under OUT:
  gt/          every view with its GT pose (for `evaluate localization`), no points;
  reference/   the database views only, with the points of POINTS_MODEL (COLMAP's SIFT
               triangulated with the GT poses) seen by them: Aachen's SIFT model;
  reference_poses/  the same views without points (the poses `triangulate` keeps fixed);
  queries_with_intrinsics.txt   the held-out views with their GT cameras.
"""
import argparse
import os

import numpy as np


def qvec_to_rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * y * y - 2 * z * z, 2 * x * y - 2 * w * z, 2 * x * z + 2 * w * y],
                     [2 * x * y + 2 * w * z, 1 - 2 * x * x - 2 * z * z, 2 * y * z - 2 * w * x],
                     [2 * x * z - 2 * w * y, 2 * y * z + 2 * w * x, 1 - 2 * x * x - 2 * y * y]])


def read_model(folder):
    cameras, images, points = {}, {}, {}
    for line in open(os.path.join(folder, "cameras.txt")):
        if line.strip() and not line.startswith("#"):
            f = line.split()
            cameras[int(f[0])] = f[1:]
    lines = [l for l in open(os.path.join(folder, "images.txt")) if not l.startswith("#")]
    for head, obs in zip(lines[0::2], lines[1::2]):
        f = head.split()
        o = obs.split()
        images[int(f[0])] = {"q": [float(v) for v in f[1:5]], "t": [float(v) for v in f[5:8]],
                              "camera": int(f[8]), "name": f[9],
                              "obs": [(float(o[i]), float(o[i + 1]), int(o[i + 2])) for i in range(0, len(o), 3)]}
    path = os.path.join(folder, "points3D.txt")
    if os.path.exists(path):
        for line in open(path):
            if line.strip() and not line.startswith("#"):
                f = line.split()
                points[int(f[0])] = {"xyz": [float(v) for v in f[1:4]], "rgb": f[4:7], "error": f[7],
                                     "track": [(int(f[i]), int(f[i + 1])) for i in range(8, len(f), 2)]}
    return cameras, images, points


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--scene", action="append", required=True)
    parser.add_argument("--output_path", required=True)
    args = parser.parse_args()
    out = {"gt": ([], []), "reference": ([], [], []), "reference_poses": ([], [])}
    queries = []
    camera_id, image_id, point_id = 0, 0, 0
    for index, spec in enumerate(args.scene):
        name, rest = spec.split("=", 1)
        models, _, held = rest.partition(":")
        gt_path, _, points_path = models.partition(",")
        held = set(filter(None, held.split(",")))
        offset = np.array([1000.0 * index, 0, 0])
        cameras, images, _ = read_model(gt_path)
        _, sift_images, sift_points = read_model(points_path) if points_path else ({}, {}, {})
        camera_ids = {}
        for cid, fields in sorted(cameras.items()):
            camera_id += 1
            camera_ids[cid] = camera_id
            out["gt"][0].append(f"{camera_id} {' '.join(fields)}")
            out["reference"][0].append(f"{camera_id} {' '.join(fields)}")
            out["reference_poses"][0].append(f"{camera_id} {' '.join(fields)}")
        missing = held - {im["name"] for im in images.values()}
        if missing:
            raise SystemExit(f"{gt_path}: no views {sorted(missing)}")
        # The SIFT model's images by name, and which of its points the database views keep.
        sift_by_name = {im["name"]: (iid, im) for iid, im in sift_images.items()}
        new_image_ids, new_point_ids = {}, {}
        reference_images = []
        for iid, im in sorted(images.items(), key=lambda kv: kv[1]["name"]):
            image_id += 1
            R = qvec_to_rot(im["q"])
            t = np.array(im["t"]) - R @ offset  # x = R (X' - o) + t
            pose = " ".join(f"{v:.17g}" for v in [*im["q"], *t])
            full = f"{name}/{im['name']}"
            out["gt"][1].append(f"{image_id} {pose} {camera_ids[im['camera']]} {full}\n")
            if im["name"] in held:
                fields = cameras[im["camera"]]
                queries.append(f"{full} {' '.join(fields)}")
                continue
            sift = sift_by_name.get(im["name"])
            if sift:
                new_image_ids[sift[0]] = image_id
            reference_images.append((image_id, pose, camera_ids[im["camera"]], full, sift))
        kept_points = {}
        for pid, p in sorted(sift_points.items()):
            track = [(new_image_ids[i], k) for i, k in p["track"] if i in new_image_ids]
            if len(track) >= 2:
                point_id += 1
                new_point_ids[pid] = point_id
                xyz = np.array(p["xyz"]) + offset
                kept_points[point_id] = (xyz, p, track)
        for image_id_, pose, cam, full, sift in reference_images:
            obs = []
            if sift:
                for x, y, pid in sift[1]["obs"]:
                    obs.append(f"{x} {y} {new_point_ids.get(pid, -1) if pid >= 0 else -1}")
            out["reference"][1].append(f"{image_id_} {pose} {cam} {full}\n{' '.join(obs)}")
            out["reference_poses"][1].append(f"{image_id_} {pose} {cam} {full}\n")
        for pid, (xyz, p, track) in kept_points.items():
            out["reference"][2].append(f"{pid} {xyz[0]:.17g} {xyz[1]:.17g} {xyz[2]:.17g} {' '.join(p['rgb'])} "
                                       f"{p['error']} " + " ".join(f"{i} {k}" for i, k in track))
    for folder, content in out.items():
        path = os.path.join(args.output_path, folder)
        os.makedirs(path, exist_ok=True)
        with open(os.path.join(path, "cameras.txt"), "w") as f:
            f.write("".join(l + "\n" for l in content[0]))
        with open(os.path.join(path, "images.txt"), "w") as f:
            f.write("".join(l + "\n" for l in content[1]))
        with open(os.path.join(path, "points3D.txt"), "w") as f:
            f.write("".join(l + "\n" for l in (content[2] if len(content) > 2 else [])))
    with open(os.path.join(args.output_path, "queries_with_intrinsics.txt"), "w") as f:
        f.write("".join(q + "\n" for q in queries))


if __name__ == "__main__":
    main()
