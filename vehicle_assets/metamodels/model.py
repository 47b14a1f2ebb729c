"""A trained network with named inputs: what the registry stores and the dynamics model calls.

Saved as two plain files: weights.npz (numpy arrays, read with allow_pickle=False) and
metadata.json (input and output names, scaling, hidden size, algorithm, epochs, metrics), so a
model loads without unpickling any code.

Loading refuses a model that could only fail later, far from its files (a NaN trim residual, a
singular Jacobian): `ModelIntegrityError` names the file and what is wrong with it. The metadata
carries SHA-256 checksums of the weights and of the fields that define the model, so an edited or
swapped file is caught even when every value in it is plausible.

A model may have an output transformation (metamodels.output_transforms): its network was fitted
to g(y), and predict and predict_torch return g's inverse of the network's output. The metadata
records it as `output_transform`, checksummed with the defining fields, and only where it is not
the identity, so that every model saved before it existed keeps its checksum.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from vehicle_assets.metamodels.network import MapMinMax, Network
from vehicle_assets.metamodels.output_transforms import IDENTITY, check_transform, inverse

FORMAT = "vehicle_assets.metamodels.Model"
FORMAT_VERSION = 1
WEIGHTS_FILE = "weights.npz"
METADATA_FILE = "metadata.json"
CHECKSUM_KEY = "sha256"
DEFINING_FIELDS = (
    "format",
    "output_name",
    "input_names",
    "hidden",
    "n_inputs",
    "x_scaling",
    "y_scaling",
)
"""The metadata fields that define what the weights compute (checksummed with them)."""
TRANSFORM_FIELD = "output_transform"
"""The metadata field of a model's output transformation: written, and checksummed with
DEFINING_FIELDS, only where it is not the identity (absent: the identity)."""
NETWORK_ARRAYS = ("W1", "b1", "W2", "b2")


def input_matrix(frame: Any, input_names: Sequence[str], output_name: str) -> np.ndarray:
    """The (n, k) float array of a model's named inputs from a DataFrame or mapping of columns
    (KeyError naming the missing ones), or an (n, k) / (k,) array as given."""
    if isinstance(frame, pd.DataFrame | Mapping):
        missing = [n for n in input_names if n not in frame]
        if missing:
            raise KeyError(f"{output_name} model needs input columns {missing}")
        columns = [np.asarray(frame[n], dtype=np.float64).reshape(-1) for n in input_names]
        return np.column_stack(columns)
    X = np.asarray(frame, dtype=np.float64)
    return X[None, :] if X.ndim == 1 else X


class ModelIntegrityError(ValueError):
    """A stored model that is unreadable, inconsistent or altered since it was saved."""


def weights_checksum(arrays: Mapping[str, np.ndarray]) -> str:
    """SHA-256 over every array (name, dtype, shape and bytes), in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{array.dtype.str}|{array.shape}|".encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def definition_checksum(meta: Mapping[str, Any]) -> str:
    """SHA-256 of the defining metadata fields as canonical JSON (sorted keys, no spaces)."""
    fields = {key: meta.get(key) for key in DEFINING_FIELDS}
    if TRANSFORM_FIELD in meta:
        fields[TRANSFORM_FIELD] = meta[TRANSFORM_FIELD]
    text = json.dumps(fields, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


class Model:
    """`network` with `input_names` (its column order) and `output_name`.

    predict(frame) takes a DataFrame (or mapping of columns) with the named inputs; predict_torch(x)
    takes a (..., k) tensor in input_names order, physical units, and is differentiable. Both
    return `output_transform`'s inverse of the network's output (the identity: the output).
    """

    def __init__(
        self,
        network: Network,
        input_names: Sequence[str],
        output_name: str,
        metadata: Mapping[str, Any] | None = None,
        output_transform: str = IDENTITY,
    ) -> None:
        names = [str(n) for n in input_names]
        if len(names) != network.n_inputs:
            raise ValueError(
                f"{len(names)} input names for a network with {network.n_inputs} inputs"
            )
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate input names in {names}")
        self.network = network
        self.input_names = names
        self.output_name = str(output_name)
        self.metadata = dict(metadata or {})
        self.output_transform = check_transform(output_transform)

    def __repr__(self) -> str:
        transform = (
            "" if self.output_transform == IDENTITY else f", transform={self.output_transform!r}"
        )
        return (
            f"Model({self.output_name!r}, hidden={self.network.hidden}, "
            f"inputs={self.input_names}{transform})"
        )

    def _matrix(self, frame: Any) -> np.ndarray:
        return input_matrix(frame, self.input_names, self.output_name)

    def predict(self, frame: pd.DataFrame | Mapping | np.ndarray) -> np.ndarray:
        """Predictions (n,) for the named input columns of `frame` (or an (n, k) array)."""
        return inverse(self.output_transform, self.network.predict(self._matrix(frame)))

    __call__ = predict

    def predict_torch(self, x: Any) -> Any:
        """Differentiable prediction (...,) for x (..., k) in input_names order, physical units."""
        return inverse(self.output_transform, self.network.predict_torch(x))

    def save(self, directory: str | Path) -> Path:
        """Write weights.npz and metadata.json into `directory` (created if needed); the metadata
        records the SHA-256 of the weights and of the defining fields (`DEFINING_FIELDS`)."""
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        net = self.network
        arrays = {
            "W1": net.W1,
            "b1": net.b1,
            "W2": net.W2,
            "b2": np.array([net.b2], dtype=np.float64),
        }
        if net.history is not None:
            arrays["history"] = np.asarray(net.history, dtype=np.float64)
        arrays = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}
        np.savez(path / WEIGHTS_FILE, **arrays)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "output_name": self.output_name,
            "input_names": self.input_names,
            "hidden": net.hidden,
            "n_inputs": net.n_inputs,
            "n_parameters": net.n_parameters,
            "architecture": "mapminmax -> tansig hidden -> purelin output -> reverse mapminmax",
            "algorithm": net.algorithm,
            "epochs": net.epochs,
            "x_scaling": net.x_scaling.to_dict(),
            "y_scaling": net.y_scaling.to_dict(),
            "info": _jsonable(net.info),
            "metadata": _jsonable(self.metadata),
        }
        if self.output_transform != IDENTITY:
            meta[TRANSFORM_FIELD] = self.output_transform
        as_read_back = json.loads(json.dumps(meta, allow_nan=True))
        meta[CHECKSUM_KEY] = {
            "weights": weights_checksum(arrays),
            "definition": definition_checksum(as_read_back),
        }
        (path / METADATA_FILE).write_text(json.dumps(meta, indent=2, allow_nan=True))
        return path

    @classmethod
    def load_directory(cls, directory: str | Path) -> Model:
        """Read a model written by save (weights.npz + metadata.json), without unpickling.

        `directory` holds the two files, or has exactly one metadata.json below it. Refuses, with
        a `ModelIntegrityError` naming the file: a missing or unreadable file (truncated npz,
        invalid JSON; the original error chained), a missing field or array, weights that are not
        finite or whose shapes disagree with hidden / n_inputs, input or output scaling that is not
        finite or not increasing, and a checksum mismatch (weights or defining fields changed).
        Models saved before checksums were recorded (no "sha256" entry) still load, with every
        check but the checksum.
        """
        path = _model_folder(Path(directory))
        meta_file, weights_file = path / METADATA_FILE, path / WEIGHTS_FILE
        meta = _read_metadata(meta_file)
        arrays = _read_weights(weights_file)
        _check_consistent(meta, arrays, meta_file, weights_file)
        _check_checksums(meta, arrays, meta_file, weights_file)
        network = Network(
            W1=arrays["W1"],
            b1=arrays["b1"],
            W2=arrays["W2"],
            b2=float(arrays["b2"][0]),
            x_scaling=MapMinMax.from_dict(meta["x_scaling"]),
            y_scaling=MapMinMax.from_dict(meta["y_scaling"]),
            algorithm=meta.get("algorithm", ""),
            epochs=int(meta.get("epochs", 0)),
            history=arrays.get("history"),
            info=meta.get("info", {}),
        )
        try:
            return cls(
                network,
                meta["input_names"],
                meta["output_name"],
                meta.get("metadata", {}),
                meta.get(TRANSFORM_FIELD, IDENTITY),
            )
        except ValueError as error:
            raise ModelIntegrityError(f"{meta_file}: {error}") from error


def _model_folder(path: Path) -> Path:
    """The folder holding metadata.json: `path` itself or its one sub-folder that has it."""
    if (path / METADATA_FILE).is_file():
        return path
    found = sorted(path.rglob(METADATA_FILE)) if path.is_dir() else []
    if len(found) != 1:
        what = "no such folder" if not path.exists() else f"{len(found)} {METADATA_FILE} files"
        raise ModelIntegrityError(f"{path / METADATA_FILE}: missing ({what} under {path})")
    return found[0].parent


def _read_metadata(meta_file: Path) -> dict[str, Any]:
    try:
        meta = json.loads(meta_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ModelIntegrityError(f"{meta_file}: unreadable ({error})") from error
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelIntegrityError(f"{meta_file} is not a {FORMAT} file")
    missing = [key for key in DEFINING_FIELDS if key not in meta]
    if missing:
        raise ModelIntegrityError(f"{meta_file}: missing fields {missing}")
    return meta


def _read_weights(weights_file: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(weights_file, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as error:  # BadZipFile, EOFError, zlib.error, OSError, ValueError, ...
        raise ModelIntegrityError(f"{weights_file}: unreadable ({error!r})") from error
    missing = [name for name in NETWORK_ARRAYS if name not in arrays]
    if missing:
        raise ModelIntegrityError(f"{weights_file}: missing arrays {missing}")
    return arrays


def _check_consistent(
    meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray], meta_file: Path, weights_file: Path
) -> None:
    """Shapes agree with hidden / n_inputs, every weight is finite, the scalings are finite and
    increasing (an input column may be constant, xmin == xmax, as training allows)."""
    try:
        hidden, n_inputs = int(meta["hidden"]), int(meta["n_inputs"])
        names = list(meta["input_names"])
        x_scaling = MapMinMax.from_dict(meta["x_scaling"])
        y_scaling = MapMinMax.from_dict(meta["y_scaling"])
    except (KeyError, TypeError, ValueError) as error:
        raise ModelIntegrityError(f"{meta_file}: malformed field ({error!r})") from error
    if len(names) != n_inputs:
        raise ModelIntegrityError(f"{meta_file}: {len(names)} input_names but n_inputs={n_inputs}")
    expected = {"W1": (hidden, n_inputs), "b1": (hidden,), "W2": (hidden,), "b2": (1,)}
    for name, shape in expected.items():
        array = arrays[name]
        if array.shape != shape:
            raise ModelIntegrityError(
                f"{weights_file}: {name} has shape {array.shape}, the metadata "
                f"(hidden={hidden}, n_inputs={n_inputs}) needs {shape}"
            )
        if array.dtype.kind != "f" or not np.all(np.isfinite(array)):
            bad = int(np.size(array) - np.count_nonzero(np.isfinite(array)))
            raise ModelIntegrityError(
                f"{weights_file}: {name} is not finite float ({array.dtype}, {bad} non-finite)"
            )
    for label, scaling, columns in (
        ("x_scaling", x_scaling, n_inputs),
        ("y_scaling", y_scaling, 1),
    ):
        if scaling.xmin.shape != (columns,) or scaling.xmax.shape != (columns,):
            raise ModelIntegrityError(
                f"{meta_file}: {label} has {scaling.xmin.shape} / {scaling.xmax.shape} bounds "
                f"for {columns} columns"
            )
        bounds = np.concatenate([scaling.xmin, scaling.xmax, [scaling.ymin, scaling.ymax]])
        if not np.all(np.isfinite(bounds)):
            raise ModelIntegrityError(f"{meta_file}: {label} is not finite ({scaling})")
        if not scaling.ymin < scaling.ymax:
            raise ModelIntegrityError(f"{meta_file}: {label} ymin must be below ymax ({scaling})")
    reversed_inputs = [
        n for n, lo, hi in zip(names, x_scaling.xmin, x_scaling.xmax, strict=True) if lo > hi
    ]
    if reversed_inputs:
        raise ModelIntegrityError(
            f"{meta_file}: x_scaling xmin above xmax for inputs {reversed_inputs}"
        )
    if not y_scaling.xmin[0] < y_scaling.xmax[0]:
        raise ModelIntegrityError(
            f"{meta_file}: y_scaling xmin must be below xmax (a constant target does not train)"
        )


def _check_checksums(
    meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray], meta_file: Path, weights_file: Path
) -> None:
    """The recorded SHA-256 of the weights and of the defining fields, where save recorded them."""
    recorded = meta.get(CHECKSUM_KEY)
    if recorded is None:
        return  # saved before checksums were recorded
    if not isinstance(recorded, Mapping) or not {"weights", "definition"} <= set(recorded):
        raise ModelIntegrityError(f"{meta_file}: malformed {CHECKSUM_KEY} entry {recorded!r}")
    if weights_checksum(arrays) != recorded["weights"]:
        raise ModelIntegrityError(
            f"{weights_file}: the weights do not match the checksum in {meta_file.name} "
            "(changed since the model was saved)"
        )
    if definition_checksum(meta) != recorded["definition"]:
        raise ModelIntegrityError(
            f"{meta_file}: the fields {list(DEFINING_FIELDS)} do not match their checksum "
            "(changed since the model was saved)"
        )
