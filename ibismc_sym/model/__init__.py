"""The model file: read, validated with file:line:col, parsed safely into a `Model`.

    from ibismc_sym.model import load_model
    model = load_model("examples/cart_pendulum.yaml")
"""

from ibismc_sym.model.loading import Model, load_model, load_model_text

__all__ = ["Model", "load_model", "load_model_text"]
