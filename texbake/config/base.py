"""The base of every config node."""

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    """A config node: immutable, unknown keys rejected, attribute docstrings as key docs."""

    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True)
