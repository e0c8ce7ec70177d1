#!/usr/bin/env python3
"""Times the official cvg/LightGlue (PyTorch) on inputs of the sizes build/bench/lightglue_bench uses.

Random weights, adaptive off: LightGlue 9 layers x 256 (SuperPoint's) at 256 and 512 keypoints, and
LighterGlue's shape (3 layers x 96, 1 head, input 64) at 256. Prints median / p90 [ms].
Needs `scripts/install-deps.sh --fixtures` (Debian's python3-torch 1.13) and lightglue/lightglue.py
of cvg/LightGlue (commit 1fd587b) under UPSTREAM:
  /usr/bin/python3 tools/lightglue_official_bench.py UPSTREAM [threads] [reps]
"""

import importlib.util, sys, time
import torch
if not hasattr(torch.amp, "custom_fwd"):
    torch.amp.custom_fwd = lambda **kw: (lambda f: f)
spec = importlib.util.spec_from_file_location("lg", sys.argv[1] + "/lightglue/lightglue.py")
lg = importlib.util.module_from_spec(spec); spec.loader.exec_module(lg)
threads = int(sys.argv[2]) if len(sys.argv) > 2 else 2
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 10
torch.set_num_threads(threads)
torch.manual_seed(0)
def feats(n, dim):
    size = torch.tensor([[752., 480.]])
    k0 = torch.rand(1, n, 2) * size[:, None]
    d0 = torch.nn.functional.normalize(torch.randn(1, n, dim), dim=-1)
    p = torch.randperm(n)
    k1 = k0[:, p] + torch.tensor([4., 3.])
    d1 = torch.nn.functional.normalize(d0[:, p] + 0.05 * torch.randn(1, n, dim), dim=-1)
    return {"image0": {"keypoints": k0, "descriptors": d0, "image_size": size},
            "image1": {"keypoints": k1, "descriptors": d1, "image_size": size}}
def bench(model, data, reps):
    with torch.inference_mode():
        model(data)
        t = []
        for _ in range(reps):
            t0 = time.perf_counter(); model(data); t.append((time.perf_counter() - t0) * 1e3)
    t.sort()
    return t[len(t) // 2], t[min(len(t) - 1, len(t) * 9 // 10)]
sp = lg.LightGlue(features=None, input_dim=256, descriptor_dim=256, n_layers=9, num_heads=4, flash=False,
                  depth_confidence=-1, width_confidence=-1).eval()
for n in (256, 512):
    print("official LightGlue 9x256 adaptive off, %d kpts, 1 pair: median %.2f ms p90 %.2f ms" % ((n,) + bench(sp, feats(n, 256), reps)))
lt = lg.LightGlue(features=None, input_dim=64, descriptor_dim=96, n_layers=3, num_heads=1, flash=False,
                  depth_confidence=-1, width_confidence=-1).eval()
print("official LighterGlue 3x96, 256 kpts, 1 pair: median %.2f ms p90 %.2f ms" % bench(lt, feats(256, 64), reps * 5))
