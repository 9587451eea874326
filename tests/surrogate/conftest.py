import pytest

from highfidelity.runs.dataset import load_dataset

from .synthetic import write_synthetic_dataset


@pytest.fixture(scope="session")
def synthetic_data(tmp_path_factory):
    """(train, test) datasets of the analytic oracle in the real dataset format."""
    root = tmp_path_factory.mktemp("surrogate-data")
    tr = write_synthetic_dataset(root / "train", 80, seed=10)
    te = write_synthetic_dataset(root / "test", 30, seed=11)
    return load_dataset(tr), load_dataset(te)


FAST = dict(trials=2, ensemble=2, seed=5, baselines=False, learning_curve=False,
            distill_samples=1024)


@pytest.fixture(scope="session")
def trained(synthetic_data):
    """A small trained TrainingResult (fast configuration)."""
    from surrogate.pipeline import train_surrogate
    from surrogate.train import TrainConfig

    train, test = synthetic_data
    return train_surrogate(train, test, config=TrainConfig(max_epochs=80, patience=30), **FAST)
