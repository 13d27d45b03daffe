"""The simulator's semantic classes. Label images carry their own name table; this is the default one."""

CLASSES: tuple[str, ...] = (
    "none",  # no surface (sky, beyond range)
    "ground",
    "trail",
    "tunnel_floor",
    "grass",
    "vegetation",
    "mud",  # mud or water: flat to a LiDAR, a trap to the vehicle
    "rock",
    "wall",
    "door",
    "tree_trunk",
    "sign",  # object of interest
    "ceiling",
)
CLASS_ID: dict[str, int] = {name: i for i, name in enumerate(CLASSES)}
