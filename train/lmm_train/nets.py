"""The Compressor (y, q -> z; ELU), the Decompressor (x, z -> y; ReLU), the Stepper and the
Projector (ReLU), as in the reference implementation's train_*.py, with configurable widths."""
from __future__ import annotations

import torch
from torch import nn

# The hidden layers' activation of each network (the output layer has none); export writes them
# into the .lmm file, and the file's layers say which to apply from then on.
COMPRESSOR_ACTIVATION = "elu"
DECOMPRESSOR_ACTIVATION = "relu"
ACTIVATIONS = {"relu": torch.relu, "elu": nn.functional.elu}


def activate(x: torch.Tensor, activation: str) -> torch.Tensor:
    return ACTIVATIONS[activation](x)


class MLP(nn.Module):
    def __init__(self, sizes: list, activation: str):
        super().__init__()
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.activation = activation
        self.sizes = list(sizes)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i + 1 < len(self.layers):
                x = activate(x, self.activation)
        return x


def compressor(inputs: int, latent: int, hidden: list) -> MLP:
    return MLP([inputs, *hidden, latent], COMPRESSOR_ACTIVATION)


def decompressor(features: int, latent: int, outputs: int, hidden: list) -> MLP:
    return MLP([features + latent, *hidden, outputs], DECOMPRESSOR_ACTIVATION)


# The Stepper ((x, z) -> (dx, dz)) and the Projector (x -> (x, z)), as train_stepper.py and
# train_projector.py.
STEPPER_ACTIVATION = "relu"
PROJECTOR_ACTIVATION = "relu"


def stepper(features: int, latent: int, hidden: list) -> MLP:
    return MLP([features + latent, *hidden, features + latent], STEPPER_ACTIVATION)


def projector(features: int, latent: int, hidden: list) -> MLP:
    return MLP([features, *hidden, features + latent], PROJECTOR_ACTIVATION)
