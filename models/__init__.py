"""Pure models (no PyBullet): vehicles, rigid-body dynamics, sensor, target motion."""
