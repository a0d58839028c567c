"""Geometry every stage shares: camera models and GSD (camera), heading and gimbal pitch (orientation), vector helpers (vectors), batched ray casting (raycast)."""
