"""PhotoHOI's networks (paper Sec. "Hand Motion Synthesis"): the task-conditioned contact prior
(Eq. contact_prior) and the contact-conditioned grasp prior (Eq. grasp_cvae).

Shapes: B batch, M object surface points (object frame, metres, the support at z = 0), A = 6
actions (``core.types.ACTIONS``). The articulation theta is the rig's 15 x 3 joint Euler angles
flattened to 45 (``hand.euler_to_hand_pose`` maps it to MANO-style axis-angle); the wrist is a
rotation (6-D, the first two columns of the matrix) and a translation in the object frame.

- :class:`PointEncoder`: a PointNet (shared per-point MLP, max and mean pooling, an MLP head);
  points are centred and scaled by a fixed ``POINT_SCALE`` (not per shape: size matters for a grasp).
- :class:`ContactCVAE`: ``Phi_contact(G, a)``: a CVAE over per-point contact probability
  {c_j}: posterior q(z | c, G, a), standard-normal prior, a per-point decoder
  (point feature, geometry feature, action, z) -> logit c_j.
- :class:`GraspCVAE`: the point-set encoder ``y = Phi_enc({(x_j, n_j, c_j)})``, the conditional
  prior p(z | y), the posterior q(z | theta, y), the decoder D(z, y) -> theta, and the separate
  wrist-pose head W(y) -> (rot6d, translation), or H such wrists (``NetConfig.wrist_hypotheses``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

__all__ = ["ContactCVAE", "GraspCVAE", "NetConfig", "POINT_SCALE", "PointEncoder", "kl_normal", "rot6d_to_matrix"]

#: points are divided by this (m) before the networks: household objects span ~0.05-0.3 m
POINT_SCALE = 0.1
NUM_ACTIONS = 6
THETA_DIM = 45
WRIST_DIM = 9  # rot6d + translation


@dataclass(frozen=True)
class NetConfig:
    """Widths of the networks (the shipped weights' model card records them)."""

    point_width: int = 64
    feature: int = 128
    contact_latent: int = 16
    grasp_latent: int = 24
    hidden: int = 256
    #: the wrist head reads the grasp latent z too, and the posterior reads the wrist, so that z
    #: carries the wrist's mode (a head of y alone averages the modes a contact map allows)
    wrist_latent: bool = False
    #: H wrists per contact map, trained winner-takes-all: a map has no digit identity, so a
    #: two-sided (pinch) map allows the palm on either side, and one head returns their average
    #: (training.wrist_diagnosis, "synthetic"); 1 = the single head of v1-v3's weights
    wrist_hypotheses: int = 1

    def to_dict(self) -> dict:
        return asdict(self)


def _mlp(sizes: list[int], last_act: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_act:
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


class PointEncoder(nn.Module):
    """(B, M, in_dim) per-point inputs -> (B, M, width) point features and (B, out) global feature."""

    def __init__(self, in_dim: int, width: int, out: int) -> None:
        super().__init__()
        self.point = _mlp([in_dim, width, width], last_act=True)
        self.head = _mlp([2 * width, out, out])

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.point(x)
        g = torch.cat([f.max(dim=1).values, f.mean(dim=1)], dim=-1)
        return f, self.head(g)


def geometry_input(points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
    """(B, M, 6): points centred on their horizontal mean (the support stays at z = 0) and
    scaled by POINT_SCALE, with normals."""
    centre = points.mean(dim=1, keepdim=True) * points.new_tensor([1.0, 1.0, 0.0])
    return torch.cat([(points - centre) / POINT_SCALE, normals], dim=-1)


def contact_weights(contact: torch.Tensor) -> torch.Tensor:
    """(B, M) contact probabilities normalised to sum 1 per item (uniform when all are 0)."""
    c = contact + 1e-6
    return c / c.sum(-1, keepdim=True)


def kl_normal(mu_q: torch.Tensor, logvar_q: torch.Tensor, mu_p: torch.Tensor | None = None,
              logvar_p: torch.Tensor | None = None) -> torch.Tensor:
    """(B,) KL(N(mu_q, var_q) || N(mu_p, var_p)); the standard normal when p is None."""
    if mu_p is None:
        mu_p, logvar_p = torch.zeros_like(mu_q), torch.zeros_like(logvar_q)
    return 0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2) / logvar_p.exp() - 1.0).sum(-1)


def rot6d_to_matrix(r6: torch.Tensor) -> torch.Tensor:
    """(..., 6) first two columns -> (..., 3, 3) rotation (Gram-Schmidt, Zhou et al. 2019)."""
    a, b = r6[..., :3], r6[..., 3:]
    x = nn.functional.normalize(a, dim=-1)
    y = nn.functional.normalize(b - (x * b).sum(-1, keepdim=True) * x, dim=-1)
    return torch.stack([x, y, torch.cross(x, y, dim=-1)], dim=-1)


class ContactCVAE(nn.Module):
    """Task-conditioned contact prior C = Phi_contact(G, a) (Eq. contact_prior)."""

    def __init__(self, config: NetConfig = NetConfig()) -> None:
        super().__init__()
        c = config
        self.latent = c.contact_latent
        self.geometry = PointEncoder(6, c.point_width, c.feature)
        self.action = nn.Embedding(NUM_ACTIONS, 16)
        self.posterior = PointEncoder(7, c.point_width, 2 * c.contact_latent)
        self.decoder = _mlp([c.point_width + c.feature + 16 + c.contact_latent, c.hidden // 2, c.hidden // 4, 1])

    def condition(self, points, normals, action) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(point features (B, M, W), geometry feature (B, F), action embedding (B, 16))."""
        f, g = self.geometry(geometry_input(points, normals))
        return f, g, self.action(action)

    def decode(self, f, g, e, z) -> torch.Tensor:
        """(B, M) contact logits."""
        m = f.shape[1]
        ctx = torch.cat([g, e, z], dim=-1)[:, None].expand(-1, m, -1)
        return self.decoder(torch.cat([f, ctx], dim=-1)).squeeze(-1)

    def forward(self, points, normals, action, contact) -> tuple[torch.Tensor, torch.Tensor]:
        """Training pass: (contact logits (B, M), KL (B,)) with z from the posterior."""
        f, g, e = self.condition(points, normals, action)
        _, stats = self.posterior(torch.cat([geometry_input(points, normals), contact[..., None]], dim=-1))
        mu, logvar = stats.chunk(2, dim=-1)
        z = mu + torch.randn_like(mu) * (0.5 * logvar).exp()
        return self.decode(f, g, e, z), kl_normal(mu, logvar)

    @torch.no_grad()
    def sample(self, points, normals, action, z: torch.Tensor) -> torch.Tensor:
        """(B, M) contact probabilities for latents z (B, latent) (z = 0: the prior's mode)."""
        f, g, e = self.condition(points, normals, action)
        return torch.sigmoid(self.decode(f, g, e, z))


class GraspCVAE(nn.Module):
    """Contact-conditioned grasp prior (Eq. grasp_cvae) with the wrist-pose head."""

    def __init__(self, config: NetConfig = NetConfig()) -> None:
        super().__init__()
        c = config
        self.latent = c.grasp_latent
        self.encoder = PointEncoder(7, c.point_width, c.hidden)  # Phi_enc over (x, n, c)
        # y also pools the point features and the (x, n) inputs weighted by contact: where the
        # hand touches is what places the wrist
        self.mix = _mlp([c.hidden + c.point_width + 6, c.hidden, c.hidden])
        self.prior = _mlp([c.hidden, c.hidden, 2 * c.grasp_latent])
        self.wrist_latent = c.wrist_latent
        self.posterior = _mlp([c.hidden + THETA_DIM + (WRIST_DIM if c.wrist_latent else 0), c.hidden, 2 * c.grasp_latent])
        self.decoder = _mlp([c.hidden + c.grasp_latent, c.hidden, c.hidden, THETA_DIM])
        if c.wrist_hypotheses < 1:
            raise ValueError(f"NetConfig.wrist_hypotheses: expected >= 1, got {c.wrist_hypotheses}")
        self.hypotheses = c.wrist_hypotheses
        self.wrist = _mlp([c.hidden + (c.grasp_latent if c.wrist_latent else 0), c.hidden, c.hidden, WRIST_DIM * c.wrist_hypotheses])

    def encode(self, points, normals, contact) -> torch.Tensor:
        """y (B, hidden)."""
        x = geometry_input(points, normals)
        f, g = self.encoder(torch.cat([x, contact[..., None]], dim=-1))
        w = contact_weights(contact)
        return self.mix(torch.cat([g, torch.einsum("bm,bmf->bf", w, f), torch.einsum("bm,bmf->bf", w, x)], dim=-1))

    def prior_stats(self, y) -> tuple[torch.Tensor, torch.Tensor]:
        mu, logvar = self.prior(y).chunk(2, dim=-1)
        return mu, logvar.clamp(-8.0, 4.0)

    def decode(self, z, y) -> torch.Tensor:
        """theta (B, 45)."""
        return self.decoder(torch.cat([y, z], dim=-1))

    def wrist_pose(self, y, points, contact, z=None) -> tuple[torch.Tensor, torch.Tensor]:
        """(rotation (B, 3, 3), translation (B, 3) metres, object frame): the first of
        :meth:`wrist_poses` (the only one of a single head)."""
        r, t = self.wrist_poses(y, points, contact, z)
        return r[:, 0], t[:, 0]

    def wrist_poses(self, y, points, contact, z=None) -> tuple[torch.Tensor, torch.Tensor]:
        """(rotations (B, H, 3, 3), translations (B, H, 3) metres, object frame), H =
        ``wrist_hypotheses``. Each translation is the contact-weighted centroid of the points
        plus an offset predicted in that wrist's own frame (POINT_SCALE units): the wrist sits
        ~10 cm from the contact region, along the hand. With ``wrist_latent`` the head reads z
        (B, latent) too (default: the prior's mean)."""
        if self.wrist_latent:
            if z is None:
                z, _ = self.prior_stats(y)
            out = self.wrist(torch.cat([y, z], dim=-1))
        else:
            out = self.wrist(y)
        centre = torch.einsum("bm,bmj->bj", contact_weights(contact), points)
        if self.hypotheses == 1:  # v1-v3's expressions as they were: the shipped weights' wrists bit for bit
            r = rot6d_to_matrix(out[:, :6])
            return r[:, None], (centre + torch.einsum("bij,bj->bi", r, out[:, 6:]) * POINT_SCALE)[:, None]
        out = out.reshape(out.shape[0], self.hypotheses, WRIST_DIM)
        r = rot6d_to_matrix(out[..., :6])
        return r, centre[:, None] + torch.einsum("bhij,bhj->bhi", r, out[..., 6:]) * POINT_SCALE

    def forward(self, points, normals, contact, theta, wrist=None) -> dict[str, torch.Tensor]:
        """Training pass: decoded theta from the posterior, KL(q || p), the wrist prediction (the
        first, and all H as ``wrist_r_all`` (B, H, 3, 3) / ``wrist_t_all`` (B, H, 3));
        ``wrist`` (rot6d (B, 6), translation (B, 3) m, object frame) feeds the posterior when
        ``wrist_latent`` is set."""
        y = self.encode(points, normals, contact)
        mu_p, lv_p = self.prior_stats(y)
        post_in = [y, theta]
        if self.wrist_latent:
            if wrist is None:
                raise ValueError("a GraspCVAE with wrist_latent trains on the true wrist (wrist=(r6d (B, 6), t (B, 3)))")
            post_in.append(torch.cat([wrist[0], wrist[1] / POINT_SCALE], dim=-1))
        mu_q, lv_q = self.posterior(torch.cat(post_in, dim=-1)).chunk(2, dim=-1)
        lv_q = lv_q.clamp(-8.0, 4.0)
        z = mu_q + torch.randn_like(mu_q) * (0.5 * lv_q).exp()
        r, t = self.wrist_poses(y, points, contact, z if self.wrist_latent else None)
        return {"theta": self.decode(z, y), "kl": kl_normal(mu_q, lv_q, mu_p, lv_p), "wrist_r": r[:, 0], "wrist_t": t[:, 0],
                "wrist_r_all": r, "wrist_t_all": t}
