"""The Compressor (y, q -> z; ELU) and the Decompressor (x, z -> y; ReLU), as in the reference
implementation's train_decompressor.py, with configurable widths."""
from __future__ import annotations

import torch
from torch import nn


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
                x = torch.relu(x) if self.activation == "relu" else nn.functional.elu(x)
        return x


def compressor(inputs: int, latent: int, hidden: list) -> MLP:
    return MLP([inputs, *hidden, latent], "elu")


def decompressor(features: int, latent: int, outputs: int, hidden: list) -> MLP:
    return MLP([features + latent, *hidden, outputs], "relu")
