#!/usr/bin/env python3
"""A generated collection for cost measurements (scripts/benchmarks/retrieval_scale_benchmark.sh): N small
images, each a random perspective view (a warped crop) of one of the training photos, written
as JPEG into folders of 1000 (scene_SSS/view_NNNNN.jpg; the photo is the scene). Deterministic
for a seed; an existing image is kept, so a larger N extends a smaller collection.

Usage: generate_collection.py --photos DIR --output_path DIR --num_images N [--size 320x240]
"""
import argparse
import os
import random

import cv2
import numpy as np


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--photos", required=True)
    parser.add_argument("--output_path", required=True)
    parser.add_argument("--num_images", type=int, required=True)
    parser.add_argument("--size", default="320x240")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    photos = sorted(os.path.join(root, f) for root, _, files in os.walk(args.photos) for f in files
                    if f.lower().endswith((".jpg", ".jpeg", ".png")))
    # Each view's scene comes from its own seed; the views are made scene by scene so that one
    # photo is decoded once.
    by_scene = {}
    for i in range(args.num_images):
        by_scene.setdefault(random.Random(args.seed * 1000003 + i).randrange(len(photos)), []).append(i)
    for scene, views in sorted(by_scene.items()):
        image = None
        for i in views:
            rng = random.Random(args.seed * 1000003 + i)
            rng.randrange(len(photos))  # The scene, drawn above.
            path = os.path.join(args.output_path, f"part_{i // 1000:03d}", f"scene_{scene:03d}_view_{i:05d}.jpg")
            if os.path.exists(path):
                continue
            if image is None:
                image = cv2.imread(photos[scene], cv2.IMREAD_COLOR)
            h, w = image.shape[:2]
            # A crop of 40-90 % of the photo, its corners moved by up to 8 % of its size.
            cw, ch = w * rng.uniform(0.4, 0.9), h * rng.uniform(0.4, 0.9)
            x0, y0 = rng.uniform(0, w - cw), rng.uniform(0, h - ch)
            corners = np.float32([[x0, y0], [x0 + cw, y0], [x0 + cw, y0 + ch], [x0, y0 + ch]])
            corners += np.float32([[rng.uniform(-0.08, 0.08) * cw, rng.uniform(-0.08, 0.08) * ch] for _ in range(4)])
            target = np.float32([[0, 0], [width, 0], [width, height], [0, height]])
            view = cv2.warpPerspective(image, cv2.getPerspectiveTransform(corners, target), (width, height),
                                       flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REFLECT)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            cv2.imwrite(path + ".tmp.jpg", view, [cv2.IMWRITE_JPEG_QUALITY, 90])
            os.replace(path + ".tmp.jpg", path)


if __name__ == "__main__":
    main()
