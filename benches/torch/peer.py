#!/usr/bin/env python3
"""PyTorch CPU peer of objnav's training throughput.

Builds objnav's five compact models (a3c, gcn, savn, mjolnir-o, mjolnir-r: the layers, sizes and
parameter counts of `crates/agents`' `compact` preset) in PyTorch and trains them the way the
reference A3C trains: act for T steps of B lockstep environments with the autograd graph kept
(actions sampled from the softmax), bootstrap V(s_T) without dropout, returns and GAE
advantages (gamma 0.99, tau 1), the A3C loss `policy + 0.5 value` with `policy = sum -log pi(a) A
- 0.01 sum H(pi)` and `value = sum 1/2 (R - V)^2`, backward, `clip_grad_norm_(100)` (not for SAVN,
as objnav's `a3c.clip_savn = false`), one Adam step (lr 1e-4, betas 0.9/0.999, eps 1e-3, AMSGrad).

The environment is synthetic (see `SyntheticEnv` and benches/torch/README.md): seeded random
observations with the value ranges of objnav's agents bench, a step reward of -0.01, episodes
that succeed (+5) with probability 1/30 after each step or end at the 30-step training cap.
The whole loop is timed; the environment costs a few microseconds a step, so what is measured
is the network side.

Throughput is environment steps per second: (steps of all B environments) / seconds, i.e.
T * B * updates / seconds (with B = 1 a rollout ends with its episode, as in objnav).

    python benches/torch/peer.py --models a3c savn --batch 8 --rollout 20 --seconds 3
    python benches/torch/peer.py --check        # parameter counts and gradient checks only

Not part of `cargo test` or `.ci/run`; see benches/torch/README.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import sys
import time
from collections import deque

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

# ---------------------------------------------------------------------------------------------
# Sizes: objnav's compact preset (crates/agents/src/models/*.rs, docs/MODELS.md).

NUM_ACTIONS = 6
GLOVE_DIM = 300
CHANNELS = 103  # perception's map: 101 node fractions, "other", scaled depth
SIDE = 7
CELLS = SIDE * SIDE
OBJSTATE_COLS = 5  # has-box, centre x, centre y, area, cosine to the target

CONV_WIDTH = 16  # conv1 103 -> 16
TARGET_WIDTH = 32  # embed_glove 300 -> 32
ACTION_WIDTH = 10  # embed_action 6 -> 10
POINTWISE_WIDTH = 8  # pointwise (16 + 32 + 10 = 58) -> 8; flattened 392
VISUAL_OUT = CELLS * POINTWISE_WIDTH
HIDDEN = 64  # LSTM
DROPOUT = 0.25

GCN_NODES = 83
GCN_EMBED = 32
GCN_HIDDEN = 32
GRAPH_OUT = 64
MJOLNIR_NODES = 101
MJOLNIR_HIDDEN = 32
MJOLNIR_FEATURES = 5

SAVN_WINDOW = 6
SAVN_TCN_HIDDEN = 10
SAVN_GRADIENT_LIMIT = 4
SAVN_INNER_LR = 1e-4
LRELU_SLOPE = 0.01

GAMMA = 0.99
TAU = 1.0
ENTROPY_COEF = 0.01
VALUE_COEF = 0.5
MAX_GRAD_NORM = 100.0
LR = 1e-4
ADAM_EPS = 1e-3
ADAM_BETAS = (0.9, 0.999)

MODELS = ["a3c", "gcn", "savn", "mjolnir-o", "mjolnir-r"]

# objnav's `num_params()` of the compact preset (docs/MODELS.md), frozen GloVe tables included.
EXPECTED_PARAMS = {
    "a3c": 129_541,
    "gcn": 199_154,
    "savn": 129_692,
    "mjolnir-o": 226_700,
    "mjolnir-r": 206_980,
}

# ---------------------------------------------------------------------------------------------
# The reference's initialisation (SAVN utils/net_util.py; crates/agents/src/init.rs).


def weights_init_(layer: nn.Module, gain: float = 1.0) -> None:
    """`weights_init`: U(+-gain sqrt(6 / (fan_in + fan_out))) weights, zero bias."""
    w = layer.weight
    fan_in = w.shape[1] * (w[0, 0].numel() if w.dim() > 2 else 1)
    fan_out = w.shape[0] * (w[0, 0].numel() if w.dim() > 2 else 1)
    bound = gain * math.sqrt(6.0 / (fan_in + fan_out))
    with torch.no_grad():
        w.uniform_(-bound, bound)
        if layer.bias is not None:
            layer.bias.zero_()


def norm_col_init_(layer: nn.Linear, std: float) -> None:
    """`norm_col_init`: Gaussian rows of L2 norm `std`, zero bias."""
    with torch.no_grad():
        w = torch.randn_like(layer.weight)
        w *= std / w.pow(2).sum(1, keepdim=True).sqrt()
        layer.weight.copy_(w)
        layer.bias.zero_()


def lstm_cell(d_in: int) -> nn.LSTMCell:
    """PyTorch's default LSTMCell weights, both biases zeroed (as the reference)."""
    cell = nn.LSTMCell(d_in, HIDDEN)
    with torch.no_grad():
        cell.bias_ih.zero_()
        cell.bias_hh.zero_()
    return cell


def heads() -> tuple[nn.Linear, nn.Linear]:
    actor, critic = nn.Linear(HIDDEN, NUM_ACTIONS), nn.Linear(HIDDEN, 1)
    norm_col_init_(actor, 0.01)
    norm_col_init_(critic, 1.0)
    return actor, critic


def synthetic_graph(n: int, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """A random 0/1 adjacency with MJOLNIR's density (614 edges over 101 x 101, about 6 %),
    normalised as objnav's `normalize_adj` (D^-1/2 A^T D^-1/2, D the row sums, empty rows
    zero), and random GloVe-like node vectors. Values do not change the cost of dense products;
    the real priors are not needed to time the network."""
    a = (torch.rand(n, n, generator=gen) < 0.06).to(torch.get_default_dtype())
    d = a.sum(1)
    dinv = torch.where(d > 0, d.clamp_min(1e-12).rsqrt(), torch.zeros_like(d))
    adj = dinv[:, None] * a.t() * dinv[None, :]
    glove = torch.randn(n, GLOVE_DIM, generator=gen) * 0.4
    return adj, glove


# ---------------------------------------------------------------------------------------------
# Layers. Two forms compute the same function with the same parameters:
# - `objnav` (default): objnav's exact reorganisations (docs/MODELS.md, deviation 13): the map
#   is cell-major `[B, 49, 103]` and the 1x1 convolutions are matrix products over the cells;
#   the pointwise convolution is the sum of its three input blocks, so the tiled target and
#   action terms cost one `[B, 8]` product instead of 49; the first graph convolution is
#   factorised as `(A 1) (x) (v W0_view) + A (E W0_word)`. Same products as objnav's forward.
# - `literal`: the reference's PyTorch code as written (NCHW `Conv2d` over the tiled,
#   concatenated embeddings; `A X W0` over the full `[n, 2e]` / `[n, n + 300]` node features).
# The flattened visual output is channel-major in both (PyTorch's `view`), so `--check` can
# compare the forms exactly; objnav's cell-major order is a fixed permutation of the LSTM
# input columns.


class Visual(nn.Module):
    """SAVN BaseModel's visual branch: conv1 -> ReLU -> dropout; GloVe and previous-action
    embeddings (ReLU), tiled; pointwise over the concatenation -> ReLU -> dropout; flatten."""

    def __init__(self, literal: bool):
        super().__init__()
        self.literal = literal
        self.conv1 = nn.Conv2d(CHANNELS, CONV_WIDTH, 1)
        self.embed_glove = nn.Linear(GLOVE_DIM, TARGET_WIDTH)
        self.embed_action = nn.Linear(NUM_ACTIONS, ACTION_WIDTH)
        self.pointwise = nn.Conv2d(CONV_WIDTH + TARGET_WIDTH + ACTION_WIDTH, POINTWISE_WIDTH, 1)
        weights_init_(self.conv1, math.sqrt(2.0))
        weights_init_(self.embed_glove)
        weights_init_(self.embed_action)
        weights_init_(self.pointwise)

    def mask_shapes(self, b: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
        if self.literal:
            return (b, CONV_WIDTH, SIDE, SIDE), (b, POINTWISE_WIDTH, SIDE, SIDE)
        return (b, CELLS, CONV_WIDTH), (b, CELLS, POINTWISE_WIDTH)

    def draw_masks(self, b: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Inverted-dropout masks (0 or 1/(1-p)), as `F.dropout` draws them; drawn explicitly
        so SAVN can record them."""
        keep = 1.0 - DROPOUT
        s1, s2 = self.mask_shapes(b)
        return (
            torch.empty(s1).bernoulli_(keep).div_(keep),
            torch.empty(s2).bernoulli_(keep).div_(keep),
        )

    def _pw(self) -> torch.Tensor:
        return self.pointwise.weight.view(POINTWISE_WIDTH, -1)

    def forward(self, obs, target, probs, masks):
        """Returns the flattened output `[B, 392]`, the pointwise pre-activation and the action
        embedding's pre-activation."""
        b = obs.shape[0]
        g = F.relu(self.embed_glove(target))
        a_pre = self.embed_action(probs)
        a = F.relu(a_pre)
        if self.literal:
            v = F.relu(self.conv1(obs))
            if masks is not None:
                v = v * masks[0]
            gt = g.view(b, TARGET_WIDTH, 1, 1).expand(b, TARGET_WIDTH, SIDE, SIDE)
            at = a.view(b, ACTION_WIDTH, 1, 1).expand(b, ACTION_WIDTH, SIDE, SIDE)
            q = self.pointwise(torch.cat([v, gt, at], 1))
            x = F.relu(q)
            if masks is not None:
                x = x * masks[1]
            return x.flatten(1), q, a_pre
        w1 = self.conv1.weight.view(CONV_WIDTH, CHANNELS)
        v = F.relu(F.linear(obs, w1, self.conv1.bias))  # [B, 49, 16]
        if masks is not None:
            v = v * masks[0]
        w = self._pw()
        c0, c1 = CONV_WIDTH, CONV_WIDTH + TARGET_WIDTH
        tiled = F.linear(g, w[:, c0:c1]) + F.linear(a, w[:, c1:])  # [B, 8], once per row
        q = F.linear(v, w[:, :c0], self.pointwise.bias) + tiled[:, None, :]
        x = F.relu(q)
        if masks is not None:
            x = x * masks[1]
        return x.transpose(1, 2).flatten(1), q, a_pre

    def action_jvp(self, k, a_mask, dpi):
        """Change of the flattened output for a change `dpi` of the previous action
        probabilities at a recorded point (`k` = dropout mask x ReLU'(pointwise), `a_mask` =
        ReLU'(action embedding)): the path SAVN's inner gradient follows from pi_{t-1}."""
        w = self._pw()
        da = a_mask * F.linear(dpi, self.embed_action.weight)
        dq = F.linear(da, w[:, CONV_WIDTH + TARGET_WIDTH :])  # [B, 8]
        if self.literal:
            return (k * dq[:, :, None, None]).flatten(1)
        return (k * dq[:, None, :]).transpose(1, 2).flatten(1)


class SceneGraph(nn.Module):
    """The GCN's scene priors (SAVN models/gcn.py) at compact sizes: node features
    `[class_embed(view) (broadcast) || word_embed(GloVe)]` (83 x 64), three graph convolutions
    ReLU(A X W) of widths 32, 32, 1 without bias, then final_mapping 83 -> 64."""

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__()
        self.literal = literal
        adj, glove = synthetic_graph(GCN_NODES, gen)
        self.adj = nn.Parameter(adj)  # trainable, as the reference's nn.Parameter
        self.glove = nn.Parameter(glove, requires_grad=False)  # frozen
        self.word_embed = nn.Linear(GLOVE_DIM, GCN_EMBED)
        self.class_embed = nn.Linear(CHANNELS, GCN_EMBED)
        self.W0 = nn.Linear(2 * GCN_EMBED, GCN_HIDDEN, bias=False)
        self.W1 = nn.Linear(GCN_HIDDEN, GCN_HIDDEN, bias=False)
        self.W2 = nn.Linear(GCN_HIDDEN, 1, bias=False)
        self.final_mapping = nn.Linear(GCN_NODES, GRAPH_OUT)

    def forward(self, view):
        b, n, e = view.shape[0], GCN_NODES, GCN_EMBED
        ce = self.class_embed(view)  # [B, e]
        we = self.word_embed(self.glove)  # [n, e]
        if self.literal:
            x = torch.cat([ce[:, None, :].expand(b, n, e), we[None].expand(b, n, e)], 2)
            x = F.relu(self.W0(self.adj @ x))
        else:
            w = self.W0.weight
            s = self.adj.sum(1)
            x = F.relu(
                s[None, :, None] * F.linear(ce, w[:, :e])[:, None, :]
                + (self.adj @ F.linear(we, w[:, e:]))[None]
            )
        x = F.relu(self.W1(self.adj @ x))
        x = F.relu(self.W2(self.adj @ x))
        return self.final_mapping(x.view(b, n))


class ObjectGraph(nn.Module):
    """MJOLNIR's object graph (models/mjolnir_o.py) at compact sizes:
    `X0 = [class one-hot (broadcast) || node GloVe]` (101 x 401), three graph convolutions
    (32, 32, 5, no bias), concatenation with the node state, a fourth convolution 10 -> 1,
    final_mapping 101 -> 64. The one-hot is column 0 of the node state, as in objnav."""

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__()
        self.literal = literal
        n = MJOLNIR_NODES
        adj, glove = synthetic_graph(n, gen)
        self.adj = nn.Parameter(adj)
        self.glove = nn.Parameter(glove, requires_grad=False)
        self.W0 = nn.Linear(n + GLOVE_DIM, MJOLNIR_HIDDEN, bias=False)
        self.W1 = nn.Linear(MJOLNIR_HIDDEN, MJOLNIR_HIDDEN, bias=False)
        self.W2 = nn.Linear(MJOLNIR_HIDDEN, MJOLNIR_FEATURES, bias=False)
        self.W3 = nn.Linear(MJOLNIR_FEATURES + OBJSTATE_COLS, 1, bias=False)
        self.final_mapping = nn.Linear(n, GRAPH_OUT)

    def forward(self, objstate):
        b, n = objstate.shape[0], MJOLNIR_NODES
        onehot = objstate[:, :, 0]  # [B, n]
        if self.literal:
            x0 = torch.cat(
                [onehot[:, None, :].expand(b, n, n), self.glove[None].expand(b, n, GLOVE_DIM)], 2
            )
            x = F.relu(self.W0(self.adj @ x0))
        else:
            w = self.W0.weight
            s = self.adj.sum(1)
            x = F.relu(
                s[None, :, None] * F.linear(onehot, w[:, :n])[:, None, :]
                + (self.adj @ F.linear(self.glove, w[:, n:]))[None]
            )
        x = F.relu(self.W1(self.adj @ x))
        x = F.relu(self.W2(self.adj @ x))  # [B, n, 5]
        x = torch.cat([x, objstate], 2)  # [B, n, 10]
        if self.literal:
            x = F.relu(self.W3(self.adj @ x))
        else:
            x = F.relu(self.adj @ self.W3(x))
        return self.final_mapping(x.view(b, n))


# ---------------------------------------------------------------------------------------------
# Recurrent state.


class State:
    """LSTM h, c `[B, 64]`, the previous step's action probabilities `[B, 6]` (not detached
    within a rollout, as in the reference), and SAVN's adaptation state."""

    __slots__ = ("h", "c", "probs", "savn")

    def __init__(self, h, c, probs, savn=None):
        self.h, self.c, self.probs, self.savn = h, c, probs, savn

    def detach(self) -> "State":
        return State(
            self.h.detach(),
            self.c.detach(),
            self.probs.detach(),
            None if self.savn is None else self.savn.detach(),
        )

    def copy(self) -> "State":
        return State(self.h, self.c, self.probs, None if self.savn is None else self.savn.copy())


class Net(nn.Module):
    """What the training loop needs of a model."""

    kind = ""
    uses_visual = True
    uses_objstate = False
    has_dropout = True

    def __init__(self, literal: bool):
        super().__init__()
        self.literal = literal

    def initial_state(self, b: int) -> State:
        z = torch.zeros
        return State(z(b, HIDDEN), z(b, HIDDEN), z(b, NUM_ACTIONS))

    def draw_masks(self, b: int):
        return self.visual.draw_masks(b) if self.has_dropout else None

    def reset_rows(self, state: State, starts: np.ndarray) -> State:
        """Zeroes the rows whose episodes start now (SAVN rows also drop their updates)."""
        if not starts.any():
            return state
        keep = torch.as_tensor(~starts, dtype=torch.get_default_dtype())[:, None]
        savn = None
        if state.savn is not None:
            savn = state.savn.copy()
            savn.reset_rows(starts, keep)
        return State(state.h * keep, state.c * keep, state.probs * keep, savn)

    def num_params(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def num_frozen(self) -> int:
        return sum(p.numel() for p in self.parameters() if not p.requires_grad)


class A3c(Net):
    """Non-adaptive A3C (SAVN models/basemodel.py): visual branch -> LSTM 392 -> 64 -> heads."""

    kind = "a3c"

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__(literal)
        self.visual = Visual(literal)
        self.lstm = lstm_cell(VISUAL_OUT)
        self.actor, self.critic = heads()

    def step(self, obs, target, objstate, masks, state, meta=True):
        x, _, _ = self.visual(obs, target, state.probs, masks)
        h, c = self.lstm(x, (state.h, state.c))
        logits = self.actor(h)
        return logits, self.critic(h), State(h, c, F.softmax(logits, 1))


class Gcn(Net):
    """GCN scene priors: A3C's visual branch plus the graph embedding; LSTM 456 -> 64. View
    features: the mean of the map over its 49 cells (objnav's substitute for the ResNet
    class scores)."""

    kind = "gcn"

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__(literal)
        self.visual = Visual(literal)
        self.lstm = lstm_cell(VISUAL_OUT + GRAPH_OUT)
        self.actor, self.critic = heads()
        self.graph = SceneGraph(literal, gen)

    def step(self, obs, target, objstate, masks, state, meta=True):
        x, _, _ = self.visual(obs, target, state.probs, masks)
        view = obs.mean((2, 3)) if self.literal else obs.mean(1)
        g = self.graph(view)
        h, c = self.lstm(torch.cat([x, g], 1), (state.h, state.c))
        logits = self.actor(h)
        return logits, self.critic(h), State(h, c, F.softmax(logits, 1))


class MjolnirO(Net):
    """MJOLNIR-O: no visual branch, no dropout; LSTM over [node state (505) || action
    embedding (10) || graph embedding (64)] = 579 -> 64."""

    kind = "mjolnir-o"
    uses_visual = False
    uses_objstate = True
    has_dropout = False

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__(literal)
        self.embed_action = nn.Linear(NUM_ACTIONS, ACTION_WIDTH)
        weights_init_(self.embed_action)
        self.lstm = lstm_cell(MJOLNIR_NODES * OBJSTATE_COLS + ACTION_WIDTH + GRAPH_OUT)
        self.actor, self.critic = heads()
        self.graph = ObjectGraph(literal, gen)

    def step(self, obs, target, objstate, masks, state, meta=True):
        a = F.relu(self.embed_action(state.probs))
        g = self.graph(objstate)
        x = torch.cat([objstate.flatten(1), a, g], 1)
        h, c = self.lstm(x, (state.h, state.c))
        logits = self.actor(h)
        return logits, self.critic(h), State(h, c, F.softmax(logits, 1))


class MjolnirR(Net):
    """MJOLNIR-R: A3C's visual branch (with dropout) and MJOLNIR-O's graph embedding;
    LSTM 456 -> 64."""

    kind = "mjolnir-r"
    uses_objstate = True

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__(literal)
        self.visual = Visual(literal)
        self.lstm = lstm_cell(VISUAL_OUT + GRAPH_OUT)
        self.actor, self.critic = heads()
        self.graph = ObjectGraph(literal, gen)

    def step(self, obs, target, objstate, masks, state, meta=True):
        x, _, _ = self.visual(obs, target, state.probs, masks)
        g = self.graph(objstate)
        h, c = self.lstm(torch.cat([x, g], 1), (state.h, state.c))
        logits = self.actor(h)
        return logits, self.critic(h), State(h, c, F.softmax(logits, 1))


# ---------------------------------------------------------------------------------------------
# SAVN (crates/agents/src/models/savn/): A3C's policy adapted in each episode by gradient steps
# on a learned interaction loss, per environment row, in low-rank form.


class LowRank:
    """Per-row update of a linear map, dW = sum_r left_r (x) right_r (`left` `[B, R, in]`,
    `right` `[B, R, out]`), applied as two thin products and never materialised."""

    __slots__ = ("left", "right")

    def __init__(self, left, right):
        self.left, self.right = left, right

    def apply(self, x):
        return torch.bmm(torch.bmm(x.unsqueeze(1), self.left.transpose(1, 2)), self.right).squeeze(1)

    def cat(self, other: "LowRank") -> "LowRank":
        return LowRank(torch.cat([self.left, other.left], 1), torch.cat([self.right, other.right], 1))

    def drop(self, start: int, n: int) -> "LowRank":
        r = self.left.shape[1]
        cut = lambda t: torch.cat([t[:, :start], t[:, start + n : r]], 1)  # noqa: E731
        return LowRank(cut(self.left), cut(self.right))

    def map(self, f) -> "LowRank":
        return LowRank(f(self.left), f(self.right))


class Overlay:
    """The inner-loop updates in force, merged (objnav's `Overlay`): each update adds `window`
    rank terms to W_ih, W_hh and W_pi, plus changes of the gate biases and the actor bias."""

    __slots__ = ("blocks", "ih", "hh", "actor", "gate_bias", "actor_bias")

    def __init__(self, blocks, ih, hh, actor, gate_bias, actor_bias):
        self.blocks = blocks  # per update, the rows it still changes
        self.ih, self.hh, self.actor = ih, hh, actor
        self.gate_bias, self.actor_bias = gate_bias, actor_bias

    def merge(self, new: "Overlay") -> "Overlay":
        return Overlay(
            self.blocks + new.blocks,
            self.ih.cat(new.ih),
            self.hh.cat(new.hh),
            self.actor.cat(new.actor),
            self.gate_bias + new.gate_bias,
            self.actor_bias + new.actor_bias,
        )

    def reset_rows(self, rows: np.ndarray, keep) -> "Overlay | None":
        if not any((b & rows).any() for b in self.blocks):
            return self
        blocks = [b & ~rows for b in self.blocks]
        k3 = keep[:, :, None]
        o = Overlay(
            blocks,
            LowRank(self.ih.left, self.ih.right * k3),
            LowRank(self.hh.left, self.hh.right * k3),
            LowRank(self.actor.left, self.actor.right * k3),
            self.gate_bias * keep,
            self.actor_bias * keep,
        )
        for k in reversed(range(len(o.blocks))):  # drop updates no row uses any more
            if not o.blocks[k].any():
                if len(o.blocks) == 1:
                    return None
                del o.blocks[k]
                s = k * SAVN_WINDOW
                o.ih, o.hh, o.actor = (lr.drop(s, SAVN_WINDOW) for lr in (o.ih, o.hh, o.actor))
        return o

    def detach(self) -> "Overlay":
        d = lambda t: t.detach()  # noqa: E731
        return Overlay(
            [b.copy() for b in self.blocks],
            self.ih.map(d),
            self.hh.map(d),
            self.actor.map(d),
            self.gate_bias.detach(),
            self.actor_bias.detach(),
        )


class WindowStep:
    """What one step leaves for the inner gradient (objnav's `WindowStep`, plus the gate
    pre-activations and logits)."""

    __slots__ = ("x", "h_prev", "c_prev", "gates", "c", "h", "logits", "probs", "k", "a_mask")

    def __init__(self, **kw):
        for k, v in kw.items():
            setattr(self, k, v)

    def detach(self) -> "WindowStep":
        return WindowStep(**{k: getattr(self, k).detach() for k in WindowStep.__slots__})


class SavnState:
    """Steps and inner updates of each row's episode, the window of the last 6 steps (all
    rows), and the updates in force."""

    __slots__ = ("steps", "adapted", "window", "overlay")

    def __init__(self, b: int):
        self.steps = np.zeros(b, np.int64)
        self.adapted = np.zeros(b, np.int64)
        self.window: deque = deque(maxlen=SAVN_WINDOW)
        self.overlay: Overlay | None = None

    def copy(self) -> "SavnState":
        s = SavnState(len(self.steps))
        s.steps, s.adapted = self.steps.copy(), self.adapted.copy()
        s.window = deque(self.window, maxlen=SAVN_WINDOW)
        s.overlay = self.overlay
        return s

    def detach(self) -> "SavnState":
        s = self.copy()
        s.window = deque((w.detach() for w in self.window), maxlen=SAVN_WINDOW)
        s.overlay = None if self.overlay is None else self.overlay.detach()
        return s

    def reset_rows(self, rows: np.ndarray, keep) -> None:
        self.steps[rows] = 0
        self.adapted[rows] = 0
        if self.overlay is not None:
            self.overlay = self.overlay.reset_rows(rows, keep)


class Savn(Net):
    """SAVN: A3C's compact policy (same layers and initialisation) plus the learned loss
    (two causal 1-D convolutions over the window's `[h_t || pi_t]`, 6 channels of length 70:
    6 -> 10 kernel 2 dilation 1, 10 -> 1 kernel 2 dilation 2, leaky ReLU, L2 norm; 151
    parameters). Each row whose episode has run k*6 steps (k = 1..4) updates, before its next
    step, the LSTM cell and the actor head: theta' = theta - 1e-4 grad L_int, the gradient
    taken through the window's six steps. The update is kept per row in low-rank form (as
    objnav); its factors dL/dgates_t and dL/dlogits_t come from `torch.autograd.grad(...,
    create_graph=True)` over a rebuild of the window (`_pinned_grads`), so the A3C loss's
    meta-gradient goes through the inner updates, second-order terms included (objnav writes
    the same gradient out by hand)."""

    kind = "savn"

    def __init__(self, literal: bool, gen: torch.Generator):
        super().__init__(literal)
        self.visual = Visual(literal)
        self.lstm = lstm_cell(VISUAL_OUT)
        self.actor, self.critic = heads()
        k = SAVN_TCN_HIDDEN
        self.tcn0 = nn.Conv1d(SAVN_WINDOW, k, 2)
        self.tcn1 = nn.Conv1d(k, 1, 2, dilation=2)
        self.inner_updates = 0  # rows adapted, for the report
        self.inner_events = 0  # inner passes (each over all rows, for the rows due)

    def initial_state(self, b: int) -> State:
        s = super().initial_state(b)
        s.savn = SavnState(b)
        return s

    # The adapted maps with the row's updates.
    def _ih(self, x, o):
        y = F.linear(x, self.lstm.weight_ih)
        return y if o is None else y + o.ih.apply(x)

    def _hh(self, h, o):
        y = F.linear(h, self.lstm.weight_hh)
        return y if o is None else y + o.hh.apply(h)

    def _actor(self, h, o):
        y = F.linear(h, self.actor.weight)
        return y if o is None else y + o.actor.apply(h)

    @staticmethod
    def _cell(gates, c_prev):
        i, f, g, o = gates.chunk(4, 1)
        i, f, g, o = torch.sigmoid(i), torch.sigmoid(f), torch.tanh(g), torch.sigmoid(o)
        c = f * c_prev + i * g
        return o * torch.tanh(c), c

    def tcn_loss(self, x):
        """The learned loss of each row `[B]` for `x` `[B, 6, 70]` (causal: left padding)."""
        u0 = self.tcn0(F.pad(x, (1, 0)))
        u1 = self.tcn1(F.pad(F.leaky_relu(u0, LRELU_SLOPE), (2, 0)))
        y = F.leaky_relu(u1, LRELU_SLOPE)
        return torch.linalg.vector_norm(y.flatten(1), dim=1)

    def _due(self, s: SavnState) -> np.ndarray:
        w = SAVN_WINDOW
        return (
            (s.steps >= w)
            & (s.steps % w == 0)
            & (s.adapted < SAVN_GRADIENT_LIMIT)
            & (s.adapted + 1 == s.steps // w)
            & (len(s.window) == w)
        )

    def _graph_grads(self, steps, meta):
        """dL/dgates_t, dL/dlogits_t through the rollout's own autograd graph (the original
        SAVN's way). Used by `--check` only: with several rows whose windows overlap, the
        window's later steps use other rows' earlier updates, which were built with
        `create_graph` from gates inside this window, so autograd also walks every earlier
        update's double-backward graph (paths that are exactly zero for the updating rows),
        and the cost doubles with each update in a rollout."""
        x = torch.stack([torch.cat([w.h, w.probs], 1) for w in steps], 1)
        loss = self.tcn_loss(x).sum()
        wrt = [w.gates for w in steps] + [w.logits for w in steps]
        g = torch.autograd.grad(loss, wrt, create_graph=meta, retain_graph=True)
        return list(g[: len(steps)]), list(g[len(steps) :])

    def _pinned_grads(self, steps, o, meta):
        """dL/dgates_t, dL/dlogits_t of the learned loss over the window, by
        `torch.autograd.grad(create_graph=meta)` over a rebuild of the window's LSTM and actor
        steps: each step starts from its recorded gate pre-activations and logits plus a
        zero-valued leaf (what is differentiated), and the paths between steps (h, c, and
        pi_{t-1} -> action embedding -> pointwise block -> LSTM input) are zero-valued
        deviations through today's weights and the row's updates in force. So every value is
        the recorded one, the derivative is exact back-propagation through the window, and the
        recorded tensors keep their own graph for the meta-gradient: what objnav's
        hand-written gradient computes (`inner_grad.rs`), and what `_graph_grads` gives
        (`--check` compares them, first and second order). It also works on a window that
        began in the previous rollout, whose graph is gone (its records are constants then,
        as in objnav)."""
        b = steps[0].h.shape[0]
        zg = [torch.zeros(b, 4 * HIDDEN, requires_grad=True) for _ in steps]
        zz = [torch.zeros(b, NUM_ACTIONS, requires_grad=True) for _ in steps]
        hs, ps = [], []
        prev = None  # (h', c', pi') of the previous pinned step
        for t, w in enumerate(steps):
            gates = w.gates + zg[t]
            c_prev = w.c_prev
            if prev is not None:
                hp, cp, pp = prev
                up = steps[t - 1]
                dx = self.visual.action_jvp(w.k, w.a_mask, pp - up.probs)
                gates = gates + self._ih(dx, o) + self._hh(hp - up.h, o)
                c_prev = c_prev + (cp - up.c)
            h, c = self._cell(gates, c_prev)
            logits = w.logits + zz[t] + self._actor(h - w.h, o)
            p = F.softmax(logits, 1)
            hs.append(h)
            ps.append(p)
            prev = (h, c, p)
        x = torch.stack([torch.cat([h, p], 1) for h, p in zip(hs, ps)], 1)
        loss = self.tcn_loss(x).sum()
        g = torch.autograd.grad(loss, zg + zz, create_graph=meta, retain_graph=True)
        return list(g[: len(steps)]), list(g[len(steps) :])

    def inner_factors(self, s: SavnState, meta: bool, pinned: bool = True):
        steps = list(s.window)
        if pinned:
            dg, dz = self._pinned_grads(steps, s.overlay, meta)
        else:
            dg, dz = self._graph_grads(steps, meta)
        return steps, torch.stack(dg, 1), torch.stack(dz, 1)

    def adapt(self, s: SavnState, meta: bool) -> None:
        due = self._due(s)
        if not due.any():
            return
        with torch.enable_grad():
            steps, dg, dz = self.inner_factors(s, meta)
        scale = torch.as_tensor(due, dtype=dg.dtype)[:, None, None] * (-SAVN_INNER_LR)
        dg, dz = dg * scale, dz * scale
        st = lambda name: torch.stack([getattr(w, name) for w in steps], 1)  # noqa: E731
        update = Overlay(
            [due.copy()],
            LowRank(st("x"), dg),
            LowRank(st("h_prev"), dg),
            LowRank(st("h"), dz),
            2.0 * dg.sum(1),  # b_ih and b_hh get the same gradient
            dz.sum(1),
        )
        s.overlay = update if s.overlay is None else s.overlay.merge(update)
        s.adapted[due] += 1
        self.inner_updates += int(due.sum())
        self.inner_events += 1

    def step(self, obs, target, objstate, masks, state, meta=True):
        s = state.savn
        self.adapt(s, meta)
        o = s.overlay
        x, q, a_pre = self.visual(obs, target, state.probs, masks)
        gates = self._ih(x, o) + self.lstm.bias_ih + self._hh(state.h, o) + self.lstm.bias_hh
        if o is not None:
            gates = gates + o.gate_bias
        h, c = self._cell(gates, state.c)
        logits = self._actor(h, o) + self.actor.bias
        if o is not None:
            logits = logits + o.actor_bias
        probs = F.softmax(logits, 1)
        k = (q > 0).to(q.dtype)
        if masks is not None:
            k = k * masks[1]
        s.window.append(
            WindowStep(
                x=x, h_prev=state.h, c_prev=state.c, gates=gates, c=c, h=h, logits=logits,
                probs=probs, k=k, a_mask=(a_pre > 0).to(a_pre.dtype),
            )
        )
        s.steps += 1
        return logits, self.critic(h), State(h, c, probs, s)


KINDS = {"a3c": A3c, "gcn": Gcn, "savn": Savn, "mjolnir-o": MjolnirO, "mjolnir-r": MjolnirR}


def build(kind: str, literal: bool, seed: int) -> Net:
    torch.manual_seed(seed)
    gen = torch.Generator().manual_seed(seed + 1)
    return KINDS[kind](literal, gen)


# ---------------------------------------------------------------------------------------------
# The synthetic environment.


class SyntheticEnv:
    """B lockstep environments whose observations are random tensors of the real shapes and
    value ranges (those of objnav's agents bench, benches/benches/agents/main.rs):
    - map `[49][103]` (or `[103][7][7]` in the literal form): U[0, 0.2);
    - target: one of 22 fixed random GloVe-like vectors (U(-0.35, 0.35)^300), drawn per episode;
    - node state `[101][5]`: each node has a box with probability 0.08 (column 0 = 1, columns
      1-3 U[0, 1)), column 4 (cosine) U[-0.2, 0.8).
    The observations of `pool` steps are drawn once, before timing, and cycled.
    Episodes: each step pays -0.01; after each step an episode succeeds with probability
    `p_end` (+5, done) and otherwise ends at `max_steps` (done). The actions are ignored.
    A finished environment starts its next episode at the next step (its `starts` flag)."""

    def __init__(self, model: Net, b: int, seed: int, p_end: float, max_steps: int, pool: int = 64):
        self.b, self.p_end, self.max_steps = b, p_end, max_steps
        self.rng = np.random.default_rng(seed)
        gen = torch.Generator().manual_seed(seed)
        self.obs = [None] * pool
        self.objstate = [None] * pool
        for i in range(pool):
            if model.uses_visual:
                shape = (b, CHANNELS, SIDE, SIDE) if model.literal else (b, CELLS, CHANNELS)
                self.obs[i] = torch.rand(shape, generator=gen) * 0.2
            if model.uses_objstate:
                n = MJOLNIR_NODES
                box = (torch.rand(b, n, generator=gen) < 0.08).to(torch.get_default_dtype())
                os_ = torch.zeros(b, n, OBJSTATE_COLS)
                os_[:, :, 0] = box
                os_[:, :, 1:4] = torch.rand(b, n, 3, generator=gen) * box[:, :, None]
                os_[:, :, 4] = torch.rand(b, n, generator=gen) - 0.2
                self.objstate[i] = os_
        self.table = (torch.rand(22, GLOVE_DIM, generator=gen) - 0.5) * 0.7
        self.uses_target = model.uses_visual
        self.targets = self.rng.integers(0, 22, b)
        self.target = self.table[torch.as_tensor(self.targets)]
        self.t = 0
        self.lengths = np.zeros(b, np.int64)
        self.starts = np.ones(b, bool)
        self.episodes = 0

    def observe(self):
        i = self.t % len(self.obs)
        return self.obs[i], (self.target if self.uses_target else None), self.objstate[i]

    def step(self, actions) -> tuple[np.ndarray, np.ndarray]:
        self.t += 1
        self.lengths += 1
        success = self.rng.random(self.b) < self.p_end
        done = success | (self.lengths >= self.max_steps)
        rewards = np.where(success, 5.0, -0.01).astype(np.float32)
        if done.any():
            self.lengths[done] = 0
            self.episodes += int(done.sum())
            self.targets[done] = self.rng.integers(0, 22, int(done.sum()))
            self.target = self.table[torch.as_tensor(self.targets)]
        self.starts = done
        return rewards, done


# ---------------------------------------------------------------------------------------------
# Training (the reference's A3C update, objnav's settings).


def returns_and_advantages(rewards, dones, values, bootstrap, gamma=GAMMA, tau=TAU):
    """objnav's `batched_returns_and_advantages` over `[T, B]` arrays."""
    t_len = rewards.shape[0]
    ret = np.zeros_like(rewards)
    adv = np.zeros_like(rewards)
    r = bootstrap.copy()
    next_v = bootstrap.copy()
    gae = np.zeros_like(bootstrap)
    for t in reversed(range(t_len)):
        d = dones[t]
        r = np.where(d, 0.0, r)
        next_v = np.where(d, 0.0, next_v)
        gae = np.where(d, 0.0, gae)
        r = gamma * r + rewards[t]
        ret[t] = r
        delta = rewards[t] + gamma * next_v - values[t]
        gae = gae * gamma * tau + delta
        adv[t] = gae
        next_v = values[t]
    return ret, adv


class Trainer:
    def __init__(self, model: Net, env: SyntheticEnv, rollout: int, clip: float):
        self.model, self.env, self.rollout, self.clip = model, env, rollout, clip
        self.params = [p for p in model.parameters() if p.requires_grad]
        self.opt = torch.optim.Adam(self.params, lr=LR, betas=ADAM_BETAS, eps=ADAM_EPS, amsgrad=True)
        self.state = model.initial_state(env.b)

    def update(self) -> int:
        """One rollout and update; returns the environment steps taken (all rows)."""
        m, env, b = self.model, self.env, self.env.b
        state = self.state
        logits, values, actions, rewards, dones = [], [], [], [], []
        for _ in range(self.rollout):
            state = m.reset_rows(state, env.starts)
            obs, target, objstate = env.observe()
            lg, v, state = m.step(obs, target, objstate, m.draw_masks(b), state, True)
            a = torch.multinomial(state.probs.detach(), 1).squeeze(1)
            r, d = env.step(a)
            logits.append(lg)
            values.append(v)
            actions.append(a)
            rewards.append(r)
            dones.append(d)
            if b == 1 and d[0]:  # with one environment a rollout ends with its episode
                break
        n = len(rewards)
        rew, don = np.stack(rewards), np.stack(dones)
        vals = torch.cat(values, 0)  # [n*B, 1], t-major
        v_host = vals.detach().numpy().reshape(n, b).astype(np.float32)
        last = don[-1]
        if last.all():
            boot = np.zeros(b, np.float32)
        else:  # V(s_T) as a constant, without dropout
            with torch.no_grad():
                s2 = m.reset_rows(state.copy(), env.starts)
                obs, target, objstate = env.observe()
                _, vb, _ = m.step(obs, target, objstate, None, s2, False)
            boot = np.where(last, 0.0, vb[:, 0].numpy()).astype(np.float32)
        ret, adv = returns_and_advantages(rew, don, v_host, boot)
        dt = vals.dtype
        logp = F.log_softmax(torch.cat(logits, 0), 1)
        entropy = -(logp.exp() * logp).sum(1).sum()
        logp_a = logp.gather(1, torch.cat(actions)[:, None]).squeeze(1)
        adv_t = torch.as_tensor(adv.reshape(-1), dtype=dt)
        ret_t = torch.as_tensor(ret.reshape(-1), dtype=dt)
        policy = -(logp_a * adv_t).sum() - ENTROPY_COEF * entropy
        value = 0.5 * (ret_t - vals[:, 0]).pow(2).sum()
        loss = policy + VALUE_COEF * value
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        if self.clip > 0:
            torch.nn.utils.clip_grad_norm_(self.params, self.clip)
        self.opt.step()
        if not math.isfinite(loss.item()):
            raise RuntimeError(f"{m.kind}: non-finite loss")
        self.state = state.detach()
        return n * b


def measure(kind, b, t_len, threads, args) -> dict:
    torch.set_num_threads(threads)
    literal = args.form == "literal"
    model = build(kind, literal, args.seed)
    model.train()
    env = SyntheticEnv(model, b, args.seed + 17, args.episode_end_prob, args.max_episode_steps)
    clip = MAX_GRAD_NORM if (kind != "savn" or args.clip_savn) else 0.0
    tr = Trainer(model, env, t_len, clip)
    t0 = time.perf_counter()
    warm = 0
    while warm < 2 or time.perf_counter() - t0 < args.warmup:
        tr.update()
        warm += 1
    inner0 = getattr(model, "inner_updates", 0)
    events0 = getattr(model, "inner_events", 0)
    episodes0 = env.episodes
    times, steps = [], 0
    start = time.perf_counter()
    while True:
        u0 = time.perf_counter()
        steps += tr.update()
        u1 = time.perf_counter()
        times.append(u1 - u0)
        if args.updates is not None:
            if len(times) >= args.updates:
                break
        elif u1 - start >= args.seconds and len(times) >= 2:
            break
    seconds = time.perf_counter() - start
    rec = {
        "model": kind,
        "form": args.form,
        "B": b,
        "T": t_len,
        "threads": threads,
        "params": model.num_params(),
        "frozen_params": model.num_frozen(),
        "objnav_params": EXPECTED_PARAMS[kind],
        "updates": len(times),
        "env_steps": steps,
        "seconds": seconds,
        "env_steps_per_s": steps / seconds,
        "ms_per_update_median": 1e3 * statistics.median(times),
        "episodes": env.episodes - episodes0,
        "warmup_updates": warm,
        "clip": clip,
    }
    if kind == "savn":
        rec["inner_updates"] = model.inner_updates - inner0
        rec["inner_events"] = model.inner_events - events0
    return rec


# ---------------------------------------------------------------------------------------------
# Checks (--check): parameter counts, the two forms agree, SAVN's inner gradient.


def _check_forms(kind: str, b: int, steps: int) -> float:
    """Largest difference between the objnav and literal forms over `steps` steps (float64)."""
    a = build(kind, False, 3)
    lit = build(kind, True, 3)
    lit.load_state_dict(a.state_dict())
    gen = torch.Generator().manual_seed(5)
    sa, sl = a.initial_state(b), lit.initial_state(b)
    worst = 0.0
    target = (torch.rand(b, GLOVE_DIM, generator=gen) - 0.5) * 0.7
    for _ in range(steps):
        obs_l = torch.rand(b, CHANNELS, SIDE, SIDE, generator=gen) * 0.2
        obs_a = obs_l.flatten(2).transpose(1, 2).contiguous()
        os_ = torch.zeros(b, MJOLNIR_NODES, OBJSTATE_COLS)
        os_[:, :, 0] = (torch.rand(b, MJOLNIR_NODES, generator=gen) < 0.1).double()
        os_[:, :, 4] = torch.rand(b, MJOLNIR_NODES, generator=gen)
        if a.has_dropout:
            m1 = (torch.rand(b, CONV_WIDTH, SIDE, SIDE, generator=gen) > DROPOUT).double() / 0.75
            m2 = (torch.rand(b, POINTWISE_WIDTH, SIDE, SIDE, generator=gen) > DROPOUT).double() / 0.75
            ml = (m1, m2)
            ma = tuple(m.flatten(2).transpose(1, 2).contiguous() for m in ml)
        else:
            ma = ml = None
        la, va, sa = a.step(obs_a, target, os_, ma, sa)
        ll, vl, sl = lit.step(obs_l, target, os_, ml, sl)
        worst = max(worst, (la - ll).abs().max().item(), (va - vl).abs().max().item())
    return worst


def _rel(x, y) -> float:
    return ((x - y).norm() / y.norm().clamp_min(1e-30)).item()


def _check_savn() -> dict:
    """SAVN's inner gradient on 3 rows whose episodes start at steps 0, 2 and 4, so that they
    update before steps 6, 8 and 10 over overlapping windows:
    (1) on the first window the low-rank factors equal autograd's gradient w.r.t. the adapted
        weights themselves (the original SAVN's `autograd.grad(loss, params)`);
    (2) the pinned rebuild (what training uses) equals the differentiated rollout graph for
        the updating rows, values and the gradient of a function of them (second order),
        before step 6 and before step 10, where rows 0 and 1 have updated inside row 2's
        window;
    (3) every row adapts once and the meta-gradient reaches the loss network."""
    b = 3
    out = {}
    m = build("savn", False, 4)
    gen = torch.Generator().manual_seed(6)
    target = (torch.rand(b, GLOVE_DIM, generator=gen) - 0.5) * 0.7
    params = [p for p in m.parameters() if p.requires_grad]
    state = m.initial_state(b)
    st = lambda s, name: torch.stack([getattr(w, name) for w in s.window], 1)  # noqa: E731

    def compare(s, tag):
        due = torch.as_tensor(m._due(s))
        _, dg, dz = m.inner_factors(s, meta=True, pinned=False)
        _, dg2, dz2 = m.inner_factors(s, meta=True, pinned=True)
        out[f"pinned_vs_graph_{tag}"] = max(_rel(dg2[due], dg[due]), _rel(dz2[due], dz[due]))
        f = lambda g, z: (g[due] ** 2).sum() + 3.0 * (z[due] ** 2).sum()  # noqa: E731
        g1 = torch.autograd.grad(f(dg, dz), params, retain_graph=True, allow_unused=True)
        g2 = torch.autograd.grad(f(dg2, dz2), params, retain_graph=True, allow_unused=True)
        flat = lambda gs: torch.cat(  # noqa: E731
            [(torch.zeros_like(p) if g is None else g).flatten() for g, p in zip(gs, params)]
        )
        out[f"pinned_vs_graph_second_order_{tag}"] = _rel(flat(g2), flat(g1))
        return dg, dz

    for t in range(10):
        if t in (2, 4):
            state = m.reset_rows(state, np.arange(b) == t // 2)
        if t == 6:
            s = state.savn
            x = torch.stack([torch.cat([w.h, w.probs], 1) for w in s.window], 1)
            loss = m.tcn_loss(x).sum()
            wrt = [m.lstm.weight_ih, m.lstm.weight_hh, m.lstm.bias_ih, m.actor.weight, m.actor.bias]
            gw = torch.autograd.grad(loss, wrt, retain_graph=True)
            dg, dz = compare(s, "first")
            lr = [
                torch.einsum("bto,bti->oi", dg, st(s, "x")),
                torch.einsum("bto,bti->oi", dg, st(s, "h_prev")),
                dg.sum((0, 1)),
                torch.einsum("bto,bti->oi", dz, st(s, "h")),
                dz.sum((0, 1)),
            ]
            out["factors_vs_weight_grad"] = max(_rel(a, g) for a, g in zip(lr, gw))
        obs = torch.rand(b, CELLS, CHANNELS, generator=gen) * 0.2
        _, _, state = m.step(obs, target, None, m.visual.draw_masks(b), state)
    out["due_before_step_10"] = m._due(state.savn).tolist()
    compare(state.savn, "overlapping")
    obs = torch.rand(b, CELLS, CHANNELS, generator=gen) * 0.2
    lg, v, state = m.step(obs, target, None, None, state)
    out["adapted_rows"] = state.savn.adapted.tolist()
    (lg.logsumexp(1).sum() + v.sum()).backward()
    out["tcn_grad_norm"] = float(sum(p.grad.norm() ** 2 for p in (m.tcn0.weight, m.tcn1.weight)) ** 0.5)
    return out


def run_checks() -> bool:
    torch.set_default_dtype(torch.float64)
    ok = True
    print("parameters (objnav compact preset; frozen GloVe tables included):")
    for kind in MODELS:
        for literal in (False, True):
            n = build(kind, literal, 1).num_params()
            good = n == EXPECTED_PARAMS[kind]
            ok &= good
            form = "literal" if literal else "objnav"
            print(f"  {kind:<10} {form:<8} {n:>9,}  objnav {EXPECTED_PARAMS[kind]:>9,}  {'ok' if good else 'MISMATCH'}")
    print("objnav form vs literal form, 8 steps, float64 (max |difference| of logits and values):")
    for kind in MODELS:
        d = _check_forms(kind, 3, 8)
        good = d < 1e-10
        ok &= good
        print(f"  {kind:<10} {d:.2e}  {'ok' if good else 'FAIL'}")
    c = _check_savn()
    print("SAVN inner gradient, 3 rows starting at steps 0, 2, 4, float64 (relative differences):")
    for key in (
        "factors_vs_weight_grad",
        "pinned_vs_graph_first",
        "pinned_vs_graph_second_order_first",
        "pinned_vs_graph_overlapping",
        "pinned_vs_graph_second_order_overlapping",
    ):
        good = c[key] < 1e-9
        ok &= good
        print(f"  {key:<42} {c[key]:.2e}  {'ok' if good else 'FAIL'}")
    good = (
        c["due_before_step_10"] == [False, False, True]
        and c["adapted_rows"] == [1, 1, 1]
        and c["tcn_grad_norm"] > 0
    )
    ok &= good
    print(f"  inner updates per row {c['adapted_rows']}, |grad TCN| {c['tcn_grad_norm']:.3e}  {'ok' if good else 'FAIL'}")
    torch.set_default_dtype(torch.float32)
    print("all checks passed" if ok else "SOME CHECKS FAILED")
    return ok


# ---------------------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description="PyTorch CPU peer of objnav's A3C training throughput (compact models).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--models", nargs="+", default=MODELS, choices=MODELS)
    p.add_argument("--batch", nargs="+", type=int, default=[1, 8, 32], help="lockstep environments B")
    p.add_argument("--rollout", nargs="+", type=int, default=[20, 50], help="rollout length T")
    p.add_argument("--threads", nargs="+", type=int, default=[1], help="torch.set_num_threads")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--seconds", type=float, default=3.0, help="timed seconds per measurement")
    g.add_argument("--updates", type=int, default=None, help="timed updates per measurement instead")
    p.add_argument("--warmup", type=float, default=1.0, help="untimed seconds first (at least 2 updates)")
    p.add_argument("--form", choices=["objnav", "literal"], default="objnav",
                   help="objnav: objnav's exact reorganisations; literal: the reference's code as written")
    p.add_argument("--episode-end-prob", type=float, default=1.0 / 30.0,
                   help="per-step probability that an episode succeeds and ends")
    p.add_argument("--max-episode-steps", type=int, default=30, help="training step cap")
    p.add_argument("--clip-savn", action="store_true", help="clip SAVN's gradients too (objnav's default: no)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    p.add_argument("--check", action="store_true",
                   help="check parameter counts, the two forms and SAVN's inner gradient, then exit")
    args = p.parse_args(argv)

    if args.check:
        return 0 if run_checks() else 1

    torch.set_default_dtype(torch.float32)
    print(f"torch {torch.__version__}, numpy {np.__version__}, python {platform.python_version()}, "
          f"{cpu_model()}, {os.cpu_count()} cpus; form {args.form}")
    print("parameters (objnav compact preset):")
    for kind in args.models:
        m = build(kind, args.form == "literal", args.seed)
        n = m.num_params()
        flag = "matches objnav" if n == EXPECTED_PARAMS[kind] else f"objnav {EXPECTED_PARAMS[kind]:,}: MISMATCH"
        print(f"  {kind:<10} {n:>9,} ({m.num_frozen():,} frozen)  {flag}")
    header = f"{'model':<10} {'B':>3} {'T':>3} {'thr':>3} {'params':>9} {'updates':>7} {'ms/update':>10} {'env-steps/s':>12}"
    print(header, flush=True)
    results = []
    for kind in args.models:
        for threads in args.threads:
            for b in args.batch:
                for t_len in args.rollout:
                    r = measure(kind, b, t_len, threads, args)
                    results.append(r)
                    extra = (f"  ({r['inner_updates']} row updates in {r['inner_events']} inner passes)"
                             if "inner_updates" in r else "")
                    print(f"{kind:<10} {b:>3} {t_len:>3} {threads:>3} {r['params']:>9,} {r['updates']:>7} "
                          f"{r['ms_per_update_median']:>10.2f} {r['env_steps_per_s']:>12,.0f}{extra}", flush=True)
    if args.json:
        doc = {
            "format": "objnav-torch-peer",
            "version": 1,
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command_line": sys.argv,
            "machine": {"cpu": cpu_model(), "cpus": os.cpu_count(), "os": platform.platform()},
            "software": {"torch": torch.__version__, "numpy": np.__version__,
                         "python": platform.python_version()},
            "settings": {
                "form": args.form, "seconds": args.seconds, "updates": args.updates,
                "warmup_s": args.warmup, "episode_end_prob": args.episode_end_prob,
                "max_episode_steps": args.max_episode_steps, "seed": args.seed,
                "gamma": GAMMA, "tau": TAU, "entropy": ENTROPY_COEF, "value": VALUE_COEF,
                "max_grad_norm": MAX_GRAD_NORM, "clip_savn": args.clip_savn, "lr": LR,
                "adam_eps": ADAM_EPS, "adam_betas": ADAM_BETAS, "amsgrad": True,
            },
            "results": results,
        }
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=2)
            f.write("\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
