"""Scenarios (one YAML file each, validated field by field), the generic YAML-to-dataclass
builder, the search strategies and the run manifest. Pure (no ROS)."""
