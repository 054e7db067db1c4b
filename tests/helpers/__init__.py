"""What the tests share that is not a fixture: the raw hosts, the flights, the independent
reference model, the closed forms; REPO, the checkout's root."""
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
