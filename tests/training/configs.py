"""Training configs shared by the training tests."""

from surfclass.splits import SplitConfig
from surfclass.training import TrainConfig

#: a two-epoch CNN on the BorealTC fixture's motor set, one thread: seconds per run
TWO_EPOCH_CNN = TrainConfig(
    dataset="borealtc",
    model="cnn",
    features="set_1",
    split=SplitConfig(chunk_seconds=5.0),
    epochs=2,
    extend_epochs=0,
    threads=1,
)
