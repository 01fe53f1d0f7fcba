"""Small builders shared by the grounding and solving tests."""

from pslc.data.database import ObjectDatabase
from pslc.front import model_from_text


def db_from(spec: dict) -> ObjectDatabase:
    """``{"Pred": {"obs": [(args..., value)], "targets": [(args...)]}}`` -> database."""
    db = ObjectDatabase()
    for name, parts in spec.items():
        obs = parts.get("obs", [])
        if obs:
            db.add_observations(name, [r[:-1] for r in obs], [r[-1] for r in obs])
        if parts.get("targets"):
            db.add_targets(name, parts["targets"])
        if parts.get("truth"):
            t = parts["truth"]
            db.add_truth(name, [r[:-1] for r in t], [r[-1] for r in t])
    return db


def model(text: str):
    return model_from_text(text)
