from sge.settings import ServiceSettings, service_config


class FrontierConfig(ServiceSettings):
    model_config = service_config("frontier")

    cell_size: float = 0.5  # m
    extent: float = 400.0  # m, side of the square grid centred on the first pose
    max_range: float = 15.0  # m, returns beyond are not used for the map
    ray_stride: int = 4  # use every n-th return for free-space ray tracing
    obstacle_height: float = 0.15  # m above the local ground
    max_obstacle_height: float = 1.5  # m above the ground under the sensor; higher returns (canopy, ceiling) ignored
    sensor_height: float = 0.75  # m above ground
    robot_radius: float = 0.5  # m, obstacle inflation for the frontier search
    min_frontier_cells: int = 4
    blacklist_radius: float = 2.0  # m around a failed goal
    min_goal_distance: float = 1.5  # m; closer frontier cells are left to the next scan
    progress_timeout_s: float = 30.0  # sim time without getting closer -> blacklist
    completion_idle_s: float = 10.0  # no frontier for this long (sim time) -> complete
    goal_tolerance: float = 1.0  # m
