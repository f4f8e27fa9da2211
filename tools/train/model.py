"""HapticVisualNet (Sundaresan et al., CoRL 2022) as in the paper's public code, for tines.

- Image branch: a ResNet-18 (BasicBlock, [2, 2, 2, 2]) with its first conv freshly
  initialised (7x7, stride 2) and fc removed: global-average-pooled features, 8 * width
  of them (512 at the standard width 64).
- Haptic branch: LSTM(26 -> 256, 3 layers, batch_first) over [N, 1, 26] -- ONE time step
  of 26 force samples, as in the public code -- then Linear(256 -> 128) on the last step.
- Head: concat (8 * width + 128 = 640 at width 64) -> Linear -> 2 logits.
  Class 0 = vertical skewer, 1 = angled skewer.

`mode` selects the variants of the paper's ablation: "both", "haptic" (haptic-only: no
image branch) and "vision" (vision-only: no haptic branch). Every variant's forward takes
(image, haptic), so the exported ONNX files share one contract; the unused input is
ignored.

`width` (default 64 = torchvision's resnet18) sets the backbone's base channel count:
stages have width, 2w, 4w, 8w channels. Narrower backbones (16, 32) keep a model under
25 MB (width 64 is about 50 MB in float32) and make CPU training practical. Module names
follow the public code's state_dict (`resnet.0` = conv1, `resnet.1` = bn1, `resnet.4..7`
= layer1..4, `haptic_net.rnn`, `haptic_net.fc`, `linear`), so at width 64 its checkpoints
load directly (see convert.py).
"""
import torch
import torch.nn as nn
from torchvision.models.resnet import BasicBlock

MODES = ("both", "haptic", "vision")
HAPTIC_LEN = 26
IMAGE_SIZE = 200


def _stage(inplanes, planes, blocks, stride):
    down = None
    if stride != 1 or inplanes != planes:
        down = nn.Sequential(nn.Conv2d(inplanes, planes, 1, stride=stride, bias=False), nn.BatchNorm2d(planes))
    layers = [BasicBlock(inplanes, planes, stride, down)]
    layers += [BasicBlock(planes, planes) for _ in range(blocks - 1)]
    return nn.Sequential(*layers)


def image_encoder(width=64, channels=3):
    """ResNet-18 without fc, as an nn.Sequential indexed like the public code's."""
    w = width
    enc = nn.Sequential(
        nn.Conv2d(channels, w, kernel_size=7, stride=2, padding=3, bias=False),  # 0: conv1, fresh
        nn.BatchNorm2d(w),                                                       # 1: bn1
        nn.ReLU(inplace=True),                                                   # 2
        nn.MaxPool2d(kernel_size=3, stride=2, padding=1),                        # 3
        _stage(w, w, 2, 1),                                                      # 4: layer1
        _stage(w, 2 * w, 2, 2),                                                  # 5: layer2
        _stage(2 * w, 4 * w, 2, 2),                                              # 6: layer3
        _stage(4 * w, 8 * w, 2, 2),                                              # 7: layer4
        nn.AdaptiveAvgPool2d((1, 1)),                                            # 8: avgpool
    )
    for m in enc.modules():
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.ones_(m.weight)
            nn.init.zeros_(m.bias)
    return enc


class HapticBranch(nn.Module):
    def __init__(self, input_dim=HAPTIC_LEN, hidden=256, layers=3, out=128):
        super().__init__()
        self.rnn = nn.LSTM(input_dim, hidden, layers, batch_first=True)
        self.fc = nn.Linear(hidden, out)

    def forward(self, x):  # x: [N, 1, 26]; zero initial state
        seq, _ = self.rnn(x)
        return self.fc(seq[:, -1, :])


class HapticVisualNet(nn.Module):
    def __init__(self, mode="both", width=64, classes=2):
        super().__init__()
        if mode not in MODES:
            raise ValueError(f"mode {mode!r}; expected one of {MODES}")
        self.mode, self.width = mode, width
        feat = 0
        if mode in ("both", "vision"):
            self.resnet = image_encoder(width)
            feat += 8 * width
        if mode in ("both", "haptic"):
            self.haptic_net = HapticBranch()
            feat += 128
        self.linear = nn.Linear(feat, classes)

    def forward(self, image, haptic):
        """image: float32 [N, 3, 200, 200] in [0, 1], BGR planes; haptic: float32 [N, 1, 26], N."""
        parts = []
        if self.mode in ("both", "vision"):
            parts.append(torch.flatten(self.resnet(image), 1))
        if self.mode in ("both", "haptic"):
            parts.append(self.haptic_net(haptic))
        return self.linear(torch.cat(parts, dim=1) if len(parts) > 1 else parts[0])


def build(meta):
    """A model from checkpoint metadata {"mode", "width"}."""
    return HapticVisualNet(mode=meta.get("mode", "both"), width=int(meta.get("width", 64)))


def size_mb(model):
    return sum(p.numel() * p.element_size() for p in model.state_dict().values()) / 2**20
