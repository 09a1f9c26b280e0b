"""objectrec has one exception root; each error keeps the built-in bases it had."""

from __future__ import annotations

import pytest

import objectrec
from objectrec.data.errors import DataError, PartNetError, ShardError
from objectrec.errors import ObjectrecError
from objectrec.eval.datasets import DatasetError
from objectrec.eval.matching import LabelError
from objectrec.model.checkpoint import CheckpointError
from objectrec.protocol import ReconstructionError
from objectrec.registry import DeviceUnavailable, RegistryError, UnknownOption, UnknownReconstructor
from objectrec.train.recipe import RecipeError

VALUE_ERRORS = (
    RegistryError, UnknownReconstructor, UnknownOption, DeviceUnavailable, RecipeError,
    DatasetError, LabelError,
)  # fmt: skip
OTHERS = (ReconstructionError, CheckpointError, DataError, ShardError, PartNetError)


@pytest.mark.parametrize("error", VALUE_ERRORS + OTHERS, ids=lambda e: e.__name__)
def test_every_error_is_an_objectrec_error(error):
    assert issubclass(error, ObjectrecError)


def test_the_built_in_bases_stay():
    assert all(issubclass(e, ValueError) for e in VALUE_ERRORS)
    assert not any(issubclass(e, ValueError) for e in OTHERS)
    assert issubclass(UnknownOption, TypeError)
    assert objectrec.ObjectrecError is ObjectrecError
    assert objectrec.ReconstructionError is ReconstructionError
