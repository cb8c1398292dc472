"""Adam with the update rule of ``torch.optim.Adam``, the optimiser of the authors' bending code,
shared by F_tr (:mod:`~hops_graph.reference.tape`) and F_theta
(:mod:`~hops_graph.reference.pose_bend`); see ``docs/bending.md``."""
from __future__ import annotations

import numpy as np


def adam_torch(k: np.ndarray, loss_grad, iterations: int, lr: float,
               betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
    """Adam exactly as ``torch.optim.Adam`` (single-tensor path, no weight decay, no amsgrad).

    ``loss_grad(k) -> (loss, grad, extra)``. Returns the final parameters and the loss before each
    step plus after the last one. Operations follow torch's order: ``exp_avg.lerp_(g, 1 - b1)``,
    ``exp_avg_sq.mul_(b2).addcmul_(g, g, value=1 - b2)``,
    ``denom = sqrt(v) / sqrt(1 - b2^t) + eps``,
    ``param.addcdiv_(m, denom, value=-lr / (1 - b1^t))``.
    """
    b1, b2 = betas
    k = np.array(k, dtype=np.float64, copy=True)
    m = np.zeros_like(k)
    v = np.zeros_like(k)
    hist = np.empty(iterations + 1)
    w1 = 1.0 - b1
    w2 = 1.0 - b2
    for step in range(1, iterations + 1):
        loss, g, _ = loss_grad(k)
        hist[step - 1] = loss
        m += w1 * (g - m)                      # lerp with weight < 0.5: self + w * (end - self)
        v *= b2
        v += w2 * g * g
        bias_correction1 = 1.0 - b1 ** step
        bias_correction2 = 1.0 - b2 ** step
        step_size = lr / bias_correction1
        denom = np.sqrt(v) / (bias_correction2 ** 0.5) + eps
        k += -step_size * (m / denom)
    hist[iterations] = loss_grad(k)[0]
    return k, hist
