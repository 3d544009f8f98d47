"""Object point clouds: what every grasp stage trusts (P_obj)."""

from collabot.perception.cloud import PointCloud, sample_object_cloud

__all__ = ["PointCloud", "sample_object_cloud"]
