"""The simulator's semantic classes and their colours. Label images carry their own name table; this is the
default one."""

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

# One RGB colour per class: the simulator's camera renders with them, viewers draw labels with them.
PALETTE: dict[str, tuple[int, int, int]] = {
    "none": (135, 180, 230),  # sky
    "ground": (150, 150, 145),
    "trail": (190, 150, 95),
    "tunnel_floor": (110, 95, 80),
    "grass": (90, 160, 60),
    "vegetation": (35, 100, 35),
    "mud": (95, 70, 45),
    "rock": (125, 120, 115),
    "wall": (205, 195, 175),
    "door": (150, 75, 40),
    "tree_trunk": (100, 65, 35),
    "sign": (230, 40, 40),
    "ceiling": (170, 170, 185),
}
