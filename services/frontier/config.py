from typing import Literal

from sge.settings import ServiceSettings, service_config


class FrontierConfig(ServiceSettings):
    model_config = service_config("frontier")

    # nearest: the nearest frontier (explore_lite); next_best_view: the viewpoint that would see most
    # unseen volume for its travel distance (NBVP, TARE's local planner), services/frontier/nbv.py
    strategy: Literal["nearest", "next_best_view"] = "nearest"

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
    # next_best_view only (services/frontier/nbv.py, voxels.py)
    viewpoint_spacing: float = 1.5  # m between candidate viewpoints on the passable grid
    voxel_size: float = 0.5  # m, of the 3-D map of what the LiDAR has seen
    voxel_layers: int = 32  # voxels in z, centred on the first sensor height
    view_rays: int = 36  # azimuths of the fan cast to score a view
    view_elevations: int = 8  # and elevations, over the LiDAR's vertical field of view
    lidar_fov_deg: float = 30.0  # vertical, centred on the horizon
    view_height: float = 3.0  # m over a view's ground: the unseen volume counted lies below
    distance_weight: float = 0.05  # 1/m, λ of gain · exp(-λ · travel distance)
    min_gain: float = 1.0  # m³; a viewpoint that would see less is not worth driving to
    # m of travel; a farther view is driven to through a point on its route (the navigation stack plans
    # in a 40 m window around the robot)
    max_goal_distance: float = 15.0
    sure_range: float = 10.0  # m; a voxel in plain sight this close that a scan leaves unknown is unseeable
