"""One torch thread in these tests (the CI machine has 2 cores)."""

from tests.models.deepaco.conftest import one_torch_thread  # noqa: F401
