"""The MLflow pyfunc of a registered network, from code (MLflow's models-from-code): no pickle.

MLflow copies this file into every logged model and runs it when the model is loaded; the
network itself is the model's `network` artifact, the project's weights.npz + metadata.json,
read (and checksum-verified) by `structured.load_any` exactly as `registry.load_version` reads
it (a Model, or a StructuredModel of derivative networks). `predict` takes a frame with the
network's named input columns and returns its (n,)
predictions in the output's units.
"""

from __future__ import annotations

from typing import Any

import mlflow
import numpy as np
import pandas as pd
from mlflow.pyfunc import PythonModel, PythonModelContext

NETWORK_ARTIFACT = "network"
"""The key (and folder) of the weights + JSON artifact inside the logged model."""


class RegisteredNetwork(PythonModel):
    """A `vehicle_assets.metamodels.Model` behind MLflow's pyfunc interface."""

    def load_context(self, context: PythonModelContext) -> None:
        from vehicle_assets.metamodels.structured import load_any

        self.model = load_any(context.artifacts[NETWORK_ARTIFACT])

    def predict(
        self, context: PythonModelContext, model_input: pd.DataFrame, params: Any = None
    ) -> np.ndarray:
        return self.model.predict(pd.DataFrame(model_input))


mlflow.models.set_model(RegisteredNetwork())
