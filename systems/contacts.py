"""Small helpers for reading a plant's ContactResults."""

from __future__ import annotations


def find_contact(contact_results, body_a, body_b):
    """The first point-pair contact between two bodies (by BodyIndex), or None."""
    pair = {int(body_a), int(body_b)}
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if {int(info.bodyA_index()), int(info.bodyB_index())} == pair:
            return info
    return None
