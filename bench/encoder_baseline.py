#!/usr/bin/python3
"""Pure-PyTorch PointNet++ encoder, the baseline of `reorient bench encoder` and the PyTorch
side of the weight-interop check.

It implements the same network as engine/nn/encoder.h with the vectorised FPS and ball query of
the common PyTorch port of PointNet++ (a Python loop over the M centres for FPS, masked sort
for ball query), in two variants of the shared MLPs:
  linear  nn.Linear + BatchNorm1d on the (B*M*K, C) rows, with the same parameter names as
          reorient, so the state_dict that reorient exports (`encoder_state_dict.pt`,
          torch::pickle_save of a dict of tensors) loads with model.load_state_dict(...);
  conv    the usual way of PyTorch PointNet++ code: 1x1 nn.Conv2d + BatchNorm2d on a
          channels-last (B, C, M, K) tensor, which runs on oneDNN (AVX-512 where the CPU has it);
          the stronger baseline on this machine (`reorient bench encoder` reports the best).
Inference runs under torch.inference_mode().

Usage:
  encoder_baseline.py check --arch ARCH.json --state SD.pt --input X.pt --output Z.pt
      load the exported weights, embed the clouds X (B, N, C) in eval mode, save Z (B, D)
  encoder_baseline.py bench --arch ARCH.json --mode train|infer --batch B [--seconds S]
      print one JSON line: clouds/s of training (forward+backward+Adam) or inference
Runs with Debian's python3-torch (/usr/bin/python3); no other dependency.
"""
import argparse
import json
import sys
import time

import torch
import torch.nn as nn


def safe_norm(x, dim):
    # As reorient::nn::safe_norm (engine/nn/metric_loss.cpp): exact sqrt, zero at zero.
    sq = (x * x).sum(dim)
    positive = sq > 0
    root = torch.where(positive, sq, torch.ones_like(sq)).sqrt()
    return torch.where(positive, root, torch.zeros_like(sq))


def normalise(points):
    xyz = points[..., :3]
    centroid = xyz.mean(1, keepdim=True)
    centred = xyz - centroid
    radius = safe_norm(centred, 2).max(1, keepdim=True).values
    scale = torch.where(radius > 0, radius, torch.ones_like(radius))
    scaled = centred / scale.unsqueeze(2)
    return torch.cat([scaled, points[..., 3:]], 2) if points.shape[2] > 3 else scaled


def farthest_point_sample(xyz, m):
    """(B, N, 3) -> (B, m) indices; start at index 0; ties to the lowest index."""
    b, n, _ = xyz.shape
    idx = torch.zeros(b, m, dtype=torch.long)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype)
    farthest = torch.zeros(b, dtype=torch.long)
    batch = torch.arange(b)
    for i in range(m):
        idx[:, i] = farthest
        centre = xyz[batch, farthest].unsqueeze(1)
        d = ((xyz - centre) ** 2).sum(-1)
        dist = torch.minimum(dist, d)
        farthest = dist.argmax(-1)  # first maximum = lowest index
    return idx


def ball_query(xyz, centres, radius, k):
    """First k points in index order with d^2 < r^2, padded with the first one found.

    Each inside point's rank among the inside points of its ball is a cumulative sum of the
    mask, and the first k are scattered to their slots: O(N) per centre, no sort."""
    b, n, _ = xyz.shape
    m = centres.shape[1]
    d2 = ((centres.unsqueeze(2) - xyz.unsqueeze(1)) ** 2).sum(-1)  # (B, M, N)
    r2 = torch.tensor(radius * radius, dtype=xyz.dtype)
    inside = d2 < r2
    rank = inside.long().cumsum(-1) - 1
    slot = torch.where(inside & (rank < k), rank, torch.full_like(rank, k))  # slot k: discarded
    idx = torch.full((b, m, k + 1), n, dtype=torch.long)
    idx.scatter_(2, slot, torch.arange(n).view(1, 1, n).expand(b, m, n))
    idx = idx[:, :, :k]
    first = idx[:, :, :1].expand(-1, -1, k)
    idx = torch.where(idx == n, first, idx)
    # A centre with nothing inside gets its nearest point (reorient's rule; never happens for
    # centres drawn from the cloud itself).
    empty = idx == n
    if empty.any():
        nearest = d2.argmin(-1, keepdim=True).expand(-1, -1, k)
        idx = torch.where(empty, nearest, idx)
    return idx


def gather(values, idx):
    b = values.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(values, 1, flat.unsqueeze(-1).expand(-1, -1, values.shape[2]))
    return out.view(*idx.shape, values.shape[2])


class SetAbstraction(nn.Module):
    def __init__(self, stage, batch_norm, variant="linear"):
        super().__init__()
        self.ratio, self.radius, self.k = stage["ratio"], stage["radius"], stage["max_neighbours"]
        self.conv = variant == "conv"
        layers = []
        widths = stage["mlp"]
        for i in range(len(widths) - 1):
            if self.conv:
                layers.append(nn.Conv2d(widths[i], widths[i + 1], 1, bias=not batch_norm))
            else:
                layers.append(nn.Linear(widths[i], widths[i + 1], bias=not batch_norm))
            if batch_norm:
                layers.append(nn.BatchNorm2d(widths[i + 1]) if self.conv else nn.BatchNorm1d(widths[i + 1]))
            layers.append(nn.ReLU(inplace=True))
        self.mlp = nn.Sequential(*layers)
        self.in_width = widths[0]
        self.out_width = widths[-1]

    def forward(self, xyz, features):
        b, n, _ = xyz.shape
        m = max(1, min(n, int(round(self.ratio * n))))
        with torch.no_grad():
            centre_idx = farthest_point_sample(xyz, m)
        centres = gather(xyz, centre_idx)
        with torch.no_grad():
            nbr = ball_query(xyz, centres, self.radius, self.k)
        grouped = gather(xyz, nbr) - centres.unsqueeze(2)
        if features is not None:
            grouped = torch.cat([grouped, gather(features, nbr)], -1)
        if self.conv:
            # (B, M, K, C) is already the channels-last layout of (B, C, M, K); the max over K
            # on the (B, M, K, C) view reads C-contiguous rows (4x faster than amax(3) here).
            h = self.mlp(grouped.permute(0, 3, 1, 2))
            return centres, h.permute(0, 2, 3, 1).amax(2)
        h = self.mlp(grouped.reshape(-1, self.in_width))
        return centres, h.view(b, m, self.k, self.out_width).amax(2)


class PointNet2Encoder(nn.Module):
    def __init__(self, arch, variant="linear"):
        super().__init__()
        self.arch = arch
        for i, stage in enumerate(arch["stages"]):
            self.add_module("sa%d" % (i + 1), SetAbstraction(stage, arch["batch_norm"], variant))
        layers = []
        width = arch["stages"][-1]["mlp"][-1]
        for j, h in enumerate(arch["head"]):
            layers.append(nn.Linear(width, h))
            if j + 1 < len(arch["head"]):
                layers.append(nn.ReLU())
            width = h
        self.head = nn.Sequential(*layers)

    def forward(self, points):
        x = normalise(points) if self.arch["normalise"] else points
        xyz = x[..., :3].contiguous()
        features = x[..., 3:].contiguous() if self.arch["in_channels"] > 3 else None
        for i in range(len(self.arch["stages"])):
            xyz, features = getattr(self, "sa%d" % (i + 1))(xyz, features)
        pooled = features.amax(1) if self.arch["pooling"] == "max" else features.mean(1)
        return self.head(pooled)


def load_tensor(path):
    obj = torch.load(path)
    return obj if torch.is_tensor(obj) else next(iter(obj.values()))


def cmd_check(a):
    arch = json.load(open(a.arch))
    model = PointNet2Encoder(arch)
    state = torch.load(a.state)
    model.load_state_dict(state, strict=True)
    model.eval()
    x = load_tensor(a.input)
    with torch.no_grad():
        z = model(x)
    torch.save(z, a.output)
    # Also write raw float32 so the C++ side can read it without unpickling.
    z.contiguous().numpy().astype("float32").tofile(a.output + ".f32")
    print(json.dumps({"ok": True, "shape": list(z.shape)}))


def cmd_bench(a):
    arch = json.load(open(a.arch))
    torch.manual_seed(0)
    if a.threads:
        torch.set_num_threads(a.threads)
    model = PointNet2Encoder(arch, a.variant)
    if a.variant == "conv":
        model = model.to(memory_format=torch.channels_last)
    x = torch.rand(a.batch, arch["num_points"], arch["in_channels"])
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)

    def step():
        if a.mode == "train":
            model.train()
            z = model(x)
            loss = z.pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        else:
            model.eval()
            with torch.inference_mode():
                model(x)

    step()
    calls, start = 0, time.perf_counter()
    while calls < 2 or time.perf_counter() - start < a.seconds:
        step()
        calls += 1
    per = (time.perf_counter() - start) / calls
    print(json.dumps({"impl": "pytorch", "variant": a.variant, "mode": a.mode, "batch": a.batch,
                      "threads": torch.get_num_threads(), "clouds_per_s": a.batch / per,
                      "seconds_per_call": per}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check")
    c.add_argument("--arch", required=True)
    c.add_argument("--state", required=True)
    c.add_argument("--input", required=True)
    c.add_argument("--output", required=True)
    b = sub.add_parser("bench")
    b.add_argument("--arch", required=True)
    b.add_argument("--mode", choices=["train", "infer"], default="train")
    b.add_argument("--batch", type=int, default=32)
    b.add_argument("--seconds", type=float, default=2.0)
    b.add_argument("--threads", type=int, default=0)
    b.add_argument("--variant", choices=["linear", "conv"], default="conv")
    a = p.parse_args()
    return cmd_check(a) if a.cmd == "check" else cmd_bench(a)


if __name__ == "__main__":
    sys.exit(main())
