"""A Fast-SCNN-class real-time segmentation network, small enough to train on a laptop CPU.

Fast-SCNN's shape (Poudel et al. 2019): a shallow learning-to-downsample branch to 1/8, a deep
global branch to 1/32 on top of it, fused back at 1/8, and a classifier. Two changes for this use:
the pyramid pooling of the global branch is LR-ASPP's global gate (one average pool: it exports to
ONNX for any input size, where adaptive pooling into 2, 3 or 6 bins needs a size they divide), and
the classifier works at 1/4, with the 1/4 features as a skip, so thin trunks and signs survive.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv_bn(cin: int, cout: int, k: int = 3, stride: int = 1, groups: int = 1, act: bool = True) -> nn.Sequential:
    layers = [nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False), nn.BatchNorm2d(cout)]
    return nn.Sequential(*layers, nn.ReLU(inplace=True)) if act else nn.Sequential(*layers)


def ds_conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    """Depthwise-separable 3 × 3 convolution."""
    return nn.Sequential(conv_bn(cin, cin, 3, stride, groups=cin), conv_bn(cin, cout, 1))


class Bottleneck(nn.Module):
    """MobileNetV2's inverted residual."""

    def __init__(self, cin: int, cout: int, stride: int, expand: int = 6):
        super().__init__()
        mid = cin * expand
        self.block = nn.Sequential(conv_bn(cin, mid, 1), conv_bn(mid, mid, 3, stride, groups=mid),
                                   conv_bn(mid, cout, 1, act=False))
        self.residual = stride == 1 and cin == cout

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.block(x)
        return x + y if self.residual else y


def stage(cin: int, cout: int, n: int, stride: int) -> nn.Sequential:
    return nn.Sequential(Bottleneck(cin, cout, stride), *(Bottleneck(cout, cout, 1) for _ in range(n - 1)))


class GlobalGate(nn.Module):
    """LR-ASPP: features times a sigmoid gate from their global average."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.features = conv_bn(cin, cout, 1)
        self.gate = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(cin, cout, 1), nn.Sigmoid())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x) * self.gate(x)


class FastSCNN(nn.Module):
    """RGB (N, 3, H, W) in [0, 1] -> class logits (N, C, H, W); any H, W."""

    def __init__(self, num_classes: int, width: float = 1.0):
        super().__init__()
        c = [max(8, int(round(v * width))) for v in (32, 48, 64, 96, 128)]
        self.to_quarter = nn.Sequential(conv_bn(3, c[0], 3, 2), ds_conv(c[0], c[1], 2))
        self.to_eighth = ds_conv(c[1], c[2], 2)
        self.global_branch = nn.Sequential(stage(c[2], c[2], 3, 2), stage(c[2], c[3], 3, 2), stage(c[3], c[4], 3, 1),
                                           GlobalGate(c[4], c[4]))
        self.fuse_global = nn.Sequential(conv_bn(c[4], c[4], 3, groups=c[4]), conv_bn(c[4], c[4], 1, act=False))
        self.fuse_local = conv_bn(c[2], c[4], 1, act=False)
        self.reduce = conv_bn(c[4], c[2], 1)
        self.skip = conv_bn(c[1], c[2], 1, act=False)
        self.classifier = nn.Sequential(ds_conv(c[2], c[2]), nn.Conv2d(c[2], num_classes, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        quarter = self.to_quarter((x - 0.5) * 4.0)
        eighth = self.to_eighth(quarter)
        g = self.global_branch(eighth)
        g = F.interpolate(g, size=eighth.shape[2:], mode="bilinear", align_corners=False)
        fused = F.relu(self.fuse_global(g) + self.fuse_local(eighth))
        up = F.interpolate(self.reduce(fused), size=quarter.shape[2:], mode="bilinear", align_corners=False)
        logits = self.classifier(F.relu(up + self.skip(quarter)))
        return F.interpolate(logits, size=x.shape[2:], mode="bilinear", align_corners=False)


class Deployed(nn.Module):
    """What a service runs: (1, H, W, 3) uint8 RGB -> (H, W) uint8 labels and (H, W) top-class probability."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, rgb: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = rgb.permute(0, 3, 1, 2).float() / 255.0
        logits = self.net(x)[0]
        top, labels = logits.max(dim=0)
        confidence = 1.0 / torch.exp(logits - top).sum(dim=0)
        return labels.to(torch.uint8), confidence
