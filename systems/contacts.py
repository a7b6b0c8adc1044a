"""Small helpers for a plant's contact: setting a geometry's contact material, and reading
its ContactResults."""

from __future__ import annotations

from pydrake.geometry import ProximityProperties, RoleAssign


def find_contact(contact_results, body_a, body_b):
    """The first point-pair contact between two bodies (by BodyIndex), or None."""
    n = contact_results.num_point_pair_contacts()
    if n == 0:
        return None
    pair = {int(body_a), int(body_b)}
    for i in range(n):
        info = contact_results.point_pair_contact_info(i)
        if {int(info.bodyA_index()), int(info.bodyB_index())} == pair:
            return info
    return None


def set_contact_material(scene_graph, plant, geometry_id, values: dict) -> None:
    """Sets (adds or updates) the ``material`` proximity properties of a plant's geometry, e.g.
    ``{"coulomb_friction": CoulombFriction(mu, mu), "point_contact_stiffness": k,
    "hunt_crossley_dissipation": d}``."""
    props = ProximityProperties(scene_graph.model_inspector().GetProximityProperties(geometry_id))
    for name, value in values.items():
        if props.HasProperty("material", name):
            props.UpdateProperty("material", name, value)
        else:
            props.AddProperty("material", name, value)
    scene_graph.AssignRole(plant.get_source_id(), geometry_id, props, RoleAssign.kReplace)
