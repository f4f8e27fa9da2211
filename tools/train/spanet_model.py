"""SPANet (Feng et al. 2019, "Robot-Assisted Feeding: Generalizing Skewering Strategies
across Food Items on a Realistic Plate") for tines: from the pre-contact image of one item,
the success rate of each of its 6 primitives (spanet_dataset.PRIMITIVES, the order of
tines_feeding::SPANET_PRIMITIVES).

The original takes a 144x144 RGB(-D) crop and also regresses the two skewer end points;
here the skewering point comes from the pipeline's SkeweringPose (as in the HapticVisualNet
paper's re-implementation, which kept its own perception), so the network keeps only the
6 success scores. The 144x144 input is first averaged down 2x: an item spans about 40-60 px
of the 640x480 overhead frame, so the crop is already an upsampling and 72x72 keeps all of
its detail at a third of the cost. Backbone: the same narrow ResNet-18 as HapticVisualNet's
image branch (model.image_encoder; width 16 keeps the file under 3 MB), then Linear(8w ->
64) -> ReLU -> Linear(64 -> 6) logits. The exported model applies the sigmoid: `scores` in
[0, 1].
"""
import torch
import torch.nn as nn

import model as M

SIDE = 144
ACTIONS = 6


class SPANet(nn.Module):
    def __init__(self, width=16, hidden=64):
        super().__init__()
        self.width, self.hidden = width, hidden
        self.down = nn.AvgPool2d(2)
        self.resnet = M.image_encoder(width)
        self.head = nn.Sequential(nn.Linear(8 * width, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, ACTIONS))

    def forward(self, image):
        """image: float32 [N, 3, 144, 144], RGB planes in [0, 1] -> logits [N, 6]."""
        return self.head(torch.flatten(self.resnet(self.down(image)), 1))


class Scores(nn.Module):
    """What the ONNX file holds: success probabilities."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, image):
        return torch.sigmoid(self.net(image))


def build(meta):
    return SPANet(width=int(meta.get("width", 16)), hidden=int(meta.get("hidden", 64)))
