#!/usr/bin/env python3
"""How much frame motion a latent carries, and how much of the pixel difference's probe
accuracy is width (docs/results.md, "The same runs at z_bar's width").

    tests/bench/wlam/human_motion.py width DATA [FAMILY]
        ridge-classifier top-1 of the pooled pixel difference x_{t+1} - x_t (8 x 8 x 3,
        as the probe's baseline) at full width, on its top 2..32 principal directions,
        and of its magnitudes alone; split as the probe (seed % 3 == 2 is test)
    tests/bench/wlam/human_motion.py motion ANNOTATE_DIR DATA [FAMILY]
        training R^2 of a least-squares map from z_bar to that pooled pixel difference
    tests/bench/wlam/human_motion.py flow DATA [FAMILY] [ANNOTATE_DIR]
        the same classifier on the DIS flow t -> t+1 of that camera (OpenCV, the wlam
        stage's settings), average-pooled to 8 x 8 x 2, at full width and on its top 32
        principal directions; the mean squared flow t -> t+2 in the flow branch's units
        (4 px), i.e. the flow loss of predicting no motion; with ANNOTATE_DIR, the training
        R^2 of the pooled flow from z_bar
    tests/bench/wlam/human_motion.py clips ANNOTATE_DIR DATA [FAMILY] [K]
        the same classifier on clips: the concatenation of K (default 4) consecutive
        per-step features (z_bar; the pixel difference on its top 32 principal directions;
        the full pixel difference), labelled by the clip's first step

    tests/bench/wlam/human_motion.py token DATA [FAMILY] [ANNOTATE_DIR]
        the same classifier on what the encoder's frame-change token of that camera sees
        (the cell means of x_{t+1} - x_t and of |x_{t+1} - x_t| over 4 px cells, 8 x 8 x 6
        at 32 px) at full width and on its top 32 principal directions; with ANNOTATE_DIR,
        on z_bar too, for comparison

FAMILY defaults to human. The classifier is one-hot ridge regression (the best of six
penalties on the test split, the same for every feature), not the probe stage's softmax
probe: the figures compare features with each other, not with the probe table.
Needs numpy and h5py (python3-numpy, python3-h5py); `flow` also needs python3-opencv.
"""
import glob
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from zbar_stats import read_zbar  # noqa: E402


def frames(path):
    """The episode's first camera (head if recorded) in [0, 1] and its step labels."""
    with h5py.File(path) as h:
        images = h["observations/images"]
        camera = "head" if "head" in images else sorted(images.keys())[0]
        return images[camera][:].astype(np.float32) / 255, h["primitive/label"][:]


def episode(path):
    x, labels = frames(path)
    steps, size = x.shape[0], x.shape[1]
    cell = size // 8
    pooled = x.reshape(steps, 8, cell, 8, cell, 3).mean((2, 4)).reshape(steps, -1)
    return pooled[1:] - pooled[:-1], labels[:-1]


def files(data, family):
    return sorted(glob.glob(os.path.join(data, "*_%s_*.h5" % family)))


def split_of(path):
    """The probe's split of an episode file: its scene seed % 3 == 2 is test."""
    seed = int(os.path.basename(path).rsplit("_", 1)[1][:-3])
    return "test" if seed % 3 == 2 else "train"


def ridge_top1(xtr, ytr, xte, yte):
    mean, sd = xtr.mean(0), xtr.std(0) + 1e-8
    xtr, xte = (xtr - mean) / sd, (xte - mean) / sd
    onehot = np.eye(int(max(ytr.max(), yte.max())) + 1)[ytr]
    a = np.c_[xtr, np.ones(len(xtr))]
    b = np.c_[xte, np.ones(len(xte))]
    best = 0.0
    for lam in [1e-2, 1e-1, 1, 10, 100, 1000]:
        w = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ onehot)
        best = max(best, float((np.argmax(b @ w, 1) == yte).mean()))
    return best


def full_and_top32(name, split):
    """Prints the classifier's top-1 on split's features at full width and on their top
    32 principal directions (fitted on the training rows)."""
    xtr, ytr = np.concatenate(split["train"][0]), np.concatenate(split["train"][1])
    xte, yte = np.concatenate(split["test"][0]), np.concatenate(split["test"][1])
    print("%s %d: %.1f %%" % (name, xtr.shape[1], 100 * ridge_top1(xtr, ytr, xte, yte)))
    mean = xtr.mean(0)
    _, _, vt = np.linalg.svd(xtr - mean, full_matrices=False)
    p = vt[:32].T
    print("its top 32 principal directions: %.1f %%" %
          (100 * ridge_top1((xtr - mean) @ p, ytr, (xte - mean) @ p, yte)))
    return ytr, yte


def width(data, family):
    split = {"train": ([], []), "test": ([], [])}
    for f in files(data, family):
        d, y = episode(f)
        part = split[split_of(f)]
        part[0].append(d)
        part[1].append(y)
    xtr, ytr = np.concatenate(split["train"][0]), np.concatenate(split["train"][1])
    xte, yte = np.concatenate(split["test"][0]), np.concatenate(split["test"][1])
    print("full %d: %.1f %%" % (xtr.shape[1], 100 * ridge_top1(xtr, ytr, xte, yte)))
    mean = xtr.mean(0)
    _, _, vt = np.linalg.svd(xtr - mean, full_matrices=False)
    for k in [2, 4, 8, 16, 32]:
        p = vt[:k].T
        print("top %d principal directions: %.1f %%" %
              (k, 100 * ridge_top1((xtr - mean) @ p, ytr, (xte - mean) @ p, yte)))
    print("magnitudes only: %.1f %%" % (100 * ridge_top1(np.abs(xtr), ytr, np.abs(xte), yte)))


def motion(annotate, data, family):
    zs, ds = [], []
    for f in files(data, family):
        name = os.path.basename(f)[:-3]
        _, z = read_zbar(os.path.join(annotate, name + ".wlam"))
        d, _ = episode(f)
        zs.append(np.array(z, np.float32))
        ds.append(d[:len(z)])
    z, d = np.concatenate(zs), np.concatenate(ds)
    a = np.c_[z, np.ones(len(z))]
    residual = d - a @ np.linalg.lstsq(a, d, rcond=None)[0]
    print("R2 of the pooled pixel difference from z_bar (train): %.3f" %
          (1 - residual.var(0).sum() / d.var(0).sum()))
    print("active dims (std of z_bar > 0.1): %d of %d" % (int((z.std(0) > 0.1).sum()), z.shape[1]))


def dis_flow_estimator():
    """OpenCV's DIS flow with the wlam stage's settings (core/models/src/wlam/flow.cc)."""
    import cv2
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_MEDIUM)
    dis.setPatchSize(4)
    dis.setPatchStride(2)
    dis.setUseSpatialPropagation(True)
    return dis


def flow(data, family, annotate):
    import cv2
    dis = dis_flow_estimator()
    split = {"train": ([], []), "test": ([], [])}
    zero_mse, zs, pooled_all = [], [], []
    for f in files(data, family):
        with h5py.File(f) as h:
            images = h["observations/images"]
            camera = "head" if "head" in images else sorted(images.keys())[0]
            x = images[camera][:]
            labels = h["primitive/label"][:]
        gray = [cv2.cvtColor(im, cv2.COLOR_RGB2GRAY) for im in x]
        size = x.shape[1]
        cell = size // 8
        pooled = np.array([dis.calc(gray[t], gray[t + 1], None).reshape(8, cell, 8, cell, 2)
                           .mean((1, 3)).reshape(-1) for t in range(len(x) - 1)])
        zero_mse += [float(((dis.calc(gray[t], gray[t + 2], None) / 4.0) ** 2).mean())
                     for t in range(0, len(x) - 2, 5)]
        part = split[split_of(f)]
        part[0].append(pooled)
        part[1].append(labels[:-1])
        if annotate:
            _, z = read_zbar(os.path.join(annotate, os.path.basename(f)[:-3] + ".wlam"))
            zs.append(np.array(z, np.float32))
            pooled_all.append(pooled[:len(z)])
    full_and_top32("pooled flow", split)
    print("flow loss of predicting no motion (h = 2, units of 4 px): %.2e" % np.mean(zero_mse))
    if annotate:
        z, d = np.concatenate(zs), np.concatenate(pooled_all)
        a = np.c_[z, np.ones(len(z))]
        residual = d - a @ np.linalg.lstsq(a, d, rcond=None)[0]
        print("R2 of the pooled flow from z_bar (train): %.3f" %
              (1 - residual.var(0).sum() / d.var(0).sum()))


def clips(annotate, data, family, k):
    parts = {"train": [], "test": []}
    for f in files(data, family):
        d, y = episode(f)
        _, z = read_zbar(os.path.join(annotate, os.path.basename(f)[:-3] + ".wlam"))
        parts[split_of(f)].append((d, np.array(z, np.float32), y))
    dtr = np.concatenate([d for d, _, _ in parts["train"]])
    mean = dtr.mean(0)
    _, _, vt = np.linalg.svd(dtr - mean, full_matrices=False)
    features = {"z_bar": lambda d, z: z,
                "pixel difference, top 32": lambda d, z: (d - mean) @ vt[:32].T,
                "pixel difference": lambda d, z: d}

    def rows(part, feature):
        x, y = [], []
        for d, z, labels in parts[part]:
            v = feature(d[:len(z)], z)
            for t in range(len(z) - k + 1):
                x.append(v[t:t + k].reshape(-1))
                y.append(labels[t])
        return np.array(x), np.array(y)

    for name, feature in features.items():
        xtr, ytr = rows("train", feature)
        xte, yte = rows("test", feature)
        print("%s, clips of %d (%d-D): %.1f %%" %
              (name, k, xtr.shape[1], 100 * ridge_top1(xtr, ytr, xte, yte)))


def token(data, family, annotate):
    split = {"train": ([], [], []), "test": ([], [], [])}
    for f in files(data, family):
        x, labels = frames(f)
        steps, size = x.shape[0], x.shape[1]
        d = x[1:] - x[:-1]
        cells = size // 4
        pool = lambda v: v.reshape(steps - 1, cells, 4, cells, 4, 3).mean((2, 4))
        feature = np.concatenate([pool(d), pool(np.abs(d))], axis=3).reshape(steps - 1, -1)
        part = split[split_of(f)]
        part[0].append(feature)
        part[1].append(labels[:-1])
        if annotate:
            _, z = read_zbar(os.path.join(annotate, os.path.basename(f)[:-3] + ".wlam"))
            part[2].append(np.array(z, np.float32))
    ytr, yte = full_and_top32("change-token input", split)
    if annotate:
        ztr, zte = np.concatenate(split["train"][2]), np.concatenate(split["test"][2])
        print("z_bar 32: %.1f %%" % (100 * ridge_top1(ztr, ytr[:len(ztr)], zte, yte[:len(zte)])))


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "width":
        width(sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else "human")
    elif len(sys.argv) >= 4 and sys.argv[1] == "motion":
        motion(sys.argv[2], sys.argv[3], sys.argv[4] if len(sys.argv) > 4 else "human")
    elif len(sys.argv) >= 3 and sys.argv[1] == "flow":
        flow(sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else "human",
             sys.argv[4] if len(sys.argv) > 4 else None)
    elif len(sys.argv) >= 4 and sys.argv[1] == "clips":
        clips(sys.argv[2], sys.argv[3], sys.argv[4] if len(sys.argv) > 4 else "human",
              int(sys.argv[5]) if len(sys.argv) > 5 else 4)
    elif len(sys.argv) >= 3 and sys.argv[1] == "token":
        token(sys.argv[2], sys.argv[3] if len(sys.argv) > 3 else "human",
              sys.argv[4] if len(sys.argv) > 4 else None)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
