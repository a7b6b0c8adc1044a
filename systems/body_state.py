"""A body's state by name: a ``namedview`` built from the plant's own state names.

A free body's state in Drake is [qw, qx, qy, qz, x, y, z, wx, wy, wz, vx, vy, vz] (its
quaternion, position, angular velocity and velocity, all in the world). A LeafSystem that
receives such a state on a vector input port reads it through the view that
``body_state_view`` builds from ``plant.GetStateNames``, never by raw index.
"""

from __future__ import annotations

from pydrake.common.containers import namedview


def body_state_view(plant, body, name: str = "BodyState"):
    """A namedview class of the state of body's model instance (the state that
    ``plant.get_state_output_port(instance)`` gives), whose only moving joint is body's: its
    fields are the plant's state names with that joint's name taken off (``x``, ``vz``, ...)."""
    instance = body.model_instance()
    (joint,) = [j for j in map(plant.get_joint, plant.GetJointIndices(instance))
                if j.child_body().index() == body.index()] or [None]
    if joint is None or (joint.num_positions(), joint.num_velocities()) != (
            plant.num_positions(instance), plant.num_velocities(instance)):
        raise ValueError(f"the state of {body.name()!r}'s model instance is not its joint's alone")
    prefix = joint.name() + "_"
    names = plant.GetStateNames(instance, add_model_instance_prefix=False)
    if not all(n.startswith(prefix) for n in names):
        raise ValueError(f"the state names of {body.name()!r} do not start with {prefix!r}: {names}")
    return namedview(name, [n[len(prefix):] for n in names])


def require_fields(view, fields, who: str) -> None:
    """Raises unless the namedview class view has every one of fields."""
    missing = [f for f in fields if f not in view.get_fields()]
    if missing:
        raise ValueError(f"{who}: the state view {view.__name__} lacks {missing} "
                         f"(it has {list(view.get_fields())})")
