"""Trains Cairn's learned force-closure classifier and exports it to ONNX.

Reads the `.npy` sets `cairn grasp-data` writes (grasp images, scalars, analytic labels),
trains a small network to predict the analytic label, picks the decision threshold on a
validation split of the training cases, reports accuracy, precision and recall on held-out
sets (other stones than those trained on), and writes the model and its figures.

    python scripts/train_grasp_classifier.py --arch mlp|cnn --train DIR... --test NAME=DIR ... --out MODEL.onnx

Two networks (--arch):
- mlp (the shipped default, 0.011 MFLOP per grasp): the 18 scalars (among them the analytic
  test's contacts read off the cloud) -> 64 -> 64 -> 1, sigmoid; ONNX input `extras` only, so
  the planner builds no images for it.
- cnn (GPD's way, about 0.38 MFLOP per grasp): conv 2x2 stride 2 20->12 (16x16 -> 8x8), conv
  3x3 12->16, max-pool, the 16x4x4 features with the 18 scalars -> 64 -> 1, sigmoid; inputs
  `images` and `extras`. Its image layout is fixed by skills/src/grasp/image.rs: 4 views
  (along z, along x, from the +y jaw, from the -y jaw) x (occupancy, depth, normal x, y, z) of
  16x16 cells.
"""

import argparse
import json
import time

import numpy as np
import torch
from torch import nn

SIDE, PER, CH = 16, 5, 20
# The scalars (skills/src/grasp/image.rs): centre of mass over the radius of gyration (3),
# opening over the full aperture, then the analytic test on the cloud
# (skills/src/grasp/touch.rs): epsilon, antipodal, and per jaw (+y first) contacts, cone
# margin, patch centre x and z, squareness, gap.
EXTRAS, JAW0, PER_JAW = 18, 6, 6


class GraspNet(nn.Module):
    def __init__(self, mean, std):
        super().__init__()
        # The 16x16 views at 8x8 first, 2x2 cells at a time, then 16 channels: 0.38 MFLOP,
        # against 0.66 for a 3x3 stride-2 first layer and 24 channels, at the same held-out
        # precision and recall.
        self.conv = nn.Sequential(
            nn.Conv2d(CH, 12, 2, stride=2), nn.ReLU(),
            nn.Conv2d(12, 16, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
        )
        # The scalars' scale, from the training set, fixed.
        self.register_buffer("mean", mean)
        self.register_buffer("std", std)
        self.fc = nn.Sequential(nn.Linear(16 * 4 * 4 + EXTRAS, 64), nn.ReLU(), nn.Linear(64, 1))

    def logits(self, images, extras):
        e = (extras - self.mean) / self.std
        return self.fc(torch.cat([self.conv(images).flatten(1), e], 1)).squeeze(1)

    def forward(self, images, extras):
        return torch.sigmoid(self.logits(images, extras))


class ScalarNet(nn.Module):
    """The scalars alone: what the images add, the contacts on the cloud already say (on
    held-out stones the CNN was no better, and the images were a third of a plan's time)."""

    def __init__(self, mean, std):
        super().__init__()
        self.register_buffer("mean", mean)
        self.register_buffer("std", std)
        self.fc = nn.Sequential(nn.Linear(EXTRAS, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU(), nn.Linear(64, 1))

    def logits(self, images, extras):
        return self.fc((extras - self.mean) / self.std).squeeze(1)

    def forward(self, extras):
        return torch.sigmoid(self.logits(None, extras))


def load(d, images=True):
    """A set's images (None without `images`), scalars, labels and case numbers."""
    im = np.load(f"{d}/images.npy") if images else None
    return (im, np.load(f"{d}/extras.npy"),
            np.load(f"{d}/label.npy").astype(np.float32), np.load(f"{d}/case.npy"))


def flip(images, extras, axis):
    """The gripper's mirror symmetries of a batch (torch tensors, copied; images may be
    None): z (across the jaws' width) or y (the jaws swapped)."""
    ex = extras.clone()
    if axis == "z":
        ex[:, 2] *= -1
        for j in range(2):
            ex[:, JAW0 + j * PER_JAW + 3] *= -1
    else:
        ex[:, 1] *= -1
        jaw0 = ex[:, JAW0:JAW0 + PER_JAW].clone()
        ex[:, JAW0:JAW0 + PER_JAW] = ex[:, JAW0 + PER_JAW:JAW0 + 2 * PER_JAW]
        ex[:, JAW0 + PER_JAW:JAW0 + 2 * PER_JAW] = jaw0
    if images is None:
        return None, ex
    im = images.clone()
    def view(k):
        return slice(k * PER, (k + 1) * PER)
    if axis == "z":
        # View 0: rows x, cols y, depth z; view 1: rows y, cols z; jaw views: rows x, cols z.
        occ = im[:, 0] > 0
        im[:, 1] = torch.where(occ, 1.0 - im[:, 1], torch.zeros_like(im[:, 1]))
        for k in (1, 2, 3):
            im[:, view(k)] = im[:, view(k)].flip(-1)
        for k in range(4):
            im[:, k * PER + 4] *= -1
    else:
        im[:, view(0)] = im[:, view(0)].flip(-1)
        im[:, view(1)] = im[:, view(1)].flip(-2)
        jaw_plus = im[:, view(2)].clone()
        im[:, view(2)] = im[:, view(3)]
        im[:, view(3)] = jaw_plus
        for k in range(4):
            im[:, k * PER + 3] *= -1
    return im, ex


def mirrored(images, extras, k):
    """Mirror state k of a batch: 0 as it is, 1 across z, 2 the jaws swapped, 3 both."""
    if k & 1:
        images, extras = flip(images, extras, "z")
    if k & 2:
        images, extras = flip(images, extras, "y")
    return images, extras


def scores(model, images, extras, batch=4096):
    model.eval()
    out = []
    with torch.no_grad():
        for i in range(0, len(extras), batch):
            im = torch.from_numpy(images[i:i + batch]) if images is not None else None
            out.append(torch.sigmoid(model.logits(im, torch.from_numpy(extras[i:i + batch]))).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def figures(p, y, threshold):
    pred = p >= threshold
    pos = y > 0.5
    tp = int((pred & pos).sum()); fp = int((pred & ~pos).sum())
    fn = int((~pred & pos).sum()); tn = int((~pred & ~pos).sum())
    n = max(len(y), 1)
    recall = tp / max(tp + fn, 1); specificity = tn / max(tn + fp, 1)
    return {
        "hypotheses": len(y), "force_closed": int(pos.sum()),
        "accuracy": (tp + tn) / n, "precision": tp / max(tp + fp, 1), "recall": recall,
        "balanced_accuracy": (recall + specificity) / 2,
        "tp": tp, "fp": fp, "fn": fn, "tn": tn,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--train", action="append", required=True, help="DIR, training cases (repeatable)")
    ap.add_argument("--test", action="append", default=[], help="NAME=DIR, held-out stones")
    ap.add_argument("--out", required=True)
    ap.add_argument("--figures", required=True)
    ap.add_argument("--arch", choices=["mlp", "cnn"], default="mlp",
                    help="mlp: the scalars alone (shipped); cnn: grasp images and the scalars")
    ap.add_argument("--epochs", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    cnn = a.arch == "cnn"
    sets = [load(d, cnn) for d in a.train]
    images = np.concatenate([s[0] for s in sets]) if cnn else None
    extras, labels, cases = (np.concatenate(part) for part in list(zip(*sets))[1:])
    del sets
    # Validation: a tenth of the training cases (whole cases, so whole stones).
    ids = np.unique(cases)
    val_ids = rng.choice(ids, size=max(1, len(ids) // 10), replace=False)
    val = np.isin(cases, val_ids)
    tr_i, tr_e, tr_y = (images[~val] if cnn else None), extras[~val], labels[~val]
    va_i, va_e, va_y = (images[val] if cnn else None), extras[val], labels[val]
    del images
    # The symmetries: each batch in one of its four mirror states, drawn at random (held in
    # memory, the mirrors quadrupled it: 400 cases were as many as 24 GiB took).
    print(f"train {len(tr_y)} ({int(tr_y.sum())} force-closed; each batch mirrored at random), "
          f"validation {len(va_y)}", flush=True)
    # The scalars' scale, over every mirror state of up to 20000 training grasps.
    some = torch.from_numpy(rng.choice(len(tr_y), size=min(len(tr_y), 20000), replace=False))
    se = torch.from_numpy(tr_e)[some]
    f = torch.cat([mirrored(None, se, k)[1] for k in range(4)])
    model = (GraspNet if cnn else ScalarNet)(f.mean(0), f.std(0) + 1e-3)
    del f, se
    pos = max(float(tr_y.mean()), 1e-3)
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=torch.tensor(min((1 - pos) / pos, 10.0) ** 0.5))
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=3e-3, total_steps=a.epochs * (len(tr_y) // 256 + 1))
    ti = torch.from_numpy(tr_i) if cnn else None
    te, ty = torch.from_numpy(tr_e), torch.from_numpy(tr_y)
    t0 = time.time()
    for epoch in range(a.epochs):
        model.train()
        order = torch.randperm(len(ty))
        total = 0.0
        for i in range(0, len(ty), 256):
            b = order[i:i + 256]
            opt.zero_grad()
            bi, be = mirrored(ti[b] if cnn else None, te[b], int(torch.randint(4, (1,))))
            loss = loss_fn(model.logits(bi, be), ty[b])
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(b)
        pv = scores(model, va_i, va_e)
        f = figures(pv, va_y, 0.5)
        print(f"epoch {epoch + 1}: loss {total / len(ty):.4f}; validation accuracy {f['accuracy']:.4f} "
              f"precision {f['precision']:.3f} recall {f['recall']:.3f} ({time.time() - t0:.0f} s)", flush=True)
    # The threshold: the best validation accuracy among those with precision >= 0.9 (a grasp
    # the classifier passes should hold), else the best accuracy.
    pv = scores(model, va_i, va_e)
    grid = np.linspace(0.05, 0.95, 91)
    cand = [(figures(pv, va_y, t), t) for t in grid]
    good = [(f["accuracy"], t) for f, t in cand if f["precision"] >= 0.9 and f["tp"] > 0]
    threshold = float(max(good)[1] if good else max((f["accuracy"], t) for f, t in cand)[1])
    report = {"arch": a.arch, "threshold": threshold, "epochs": a.epochs, "train_hypotheses": int(len(labels) - val.sum()),
              "train_cases": int(len(ids) - len(val_ids)), "validation": figures(pv, va_y, threshold), "held_out": {}}
    for spec in a.test:
        name, d = spec.split("=", 1)
        i, e, y, c = load(d, cnn)
        f = figures(scores(model, i, e), y, threshold)
        f["cases"] = int(len(np.unique(c)))
        report["held_out"][name] = f
    # Export: inputs `images` [n,20,16,16] (cnn only) and `extras` [n,18], output
    # `probability` [n].
    model.eval()
    inputs = (torch.zeros(2, CH, SIDE, SIDE), torch.zeros(2, EXTRAS)) if cnn else (torch.zeros(2, EXTRAS),)
    names = ["images", "extras"] if cnn else ["extras"]
    torch.onnx.export(model, inputs, a.out, input_names=names, output_names=["probability"],
                      dynamic_axes={**{k: {0: "n"} for k in names}, "probability": {0: "n"}},
                      opset_version=17, dynamo=False)
    # The chosen threshold travels with the model (skills/src/grasp/learned.rs reads it).
    import onnx
    m = onnx.load(a.out)
    prop = m.metadata_props.add()
    prop.key, prop.value = "threshold", f"{threshold:.4f}"
    onnx.save(m, a.out)
    with open(a.figures, "w") as fh:
        json.dump(report, fh, indent=2)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
