"""The paper's baselines, GNM, ViNT and NoMaD, rebuilt at a CPU-friendly scale: one folder per method (its config
and model), their training (`kiterunner baseline train`) and their policies (the shared route following with the
baseline's own planner and distance head, `navigation.registry` names "gnm", "vint", "nomad")."""

from pathlib import Path

METHODS = ("gnm", "vint", "nomad")
# The published models, for the comparison recorded beside the shipped weights (parameter counts as the NoMaD paper
# compares them; images width x height).
PUBLISHED = {
    "gnm": {"parameters": 9_000_000, "image": "85x64", "context": 5, "waypoints": 5,
            "encoder": "MobileNetV2"},
    "vint": {"parameters": 31_000_000, "image": "85x64", "context": 5, "waypoints": 5,
             "encoder": "EfficientNet-B0 tokens of 512, 4-layer transformer"},
    "nomad": {"parameters": 19_000_000, "image": "96x96", "context": 3, "waypoints": 8,
              "encoder": "EfficientNet-B0 tokens of 256, 4-layer transformer, U-Net 64/128/256, DDPM-10"},
}


def model_class(method: str):
    """The model class of a baseline by name."""
    from kiterunner.errors import ConfigError

    if method == "gnm":
        from kiterunner.baselines.gnm import GNMModel

        return GNMModel
    if method == "vint":
        from kiterunner.baselines.vint import ViNTModel

        return ViNTModel
    if method == "nomad":
        from kiterunner.baselines.nomad import NoMaDModel

        return NoMaDModel
    raise ConfigError(f"unknown baseline {method!r}: choose one of {', '.join(METHODS)}")


def default_weights(method: str) -> Path:
    """Folder of a baseline's shipped checkpoint."""
    from kiterunner.outputs import shipped_weights

    return shipped_weights(method)
