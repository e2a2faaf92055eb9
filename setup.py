from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pixelsand_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    description="Pixel-particle sand simulation on off-screen OpenGL, as a ROS 2 node and a library",
    license="Apache-2.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    python_requires=">=3.10",
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/shaders", glob("shaders/*.glsl")),
        (f"share/{PACKAGE}/shaders/forces", glob("shaders/forces/*.glsl")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz") + glob("config/*.xml")),
        (f"share/{PACKAGE}/config/scenes", glob("config/scenes/*.yaml")),
        (f"share/{PACKAGE}/config/shows", glob("config/shows/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.*")),
    ],
    install_requires=["numpy", "scipy", "moderngl>=5.8", "pillow", "pyyaml", "mcap>=1.1", "mcap-ros2-support>=0.5",
                      "tqdm", "numba>=0.58"],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        "test": ["pytest", "pytest-xdist", "matplotlib", "hypothesis"],
    },
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "pixelsand = pixelsand_ros.cli:main",
            "pixelsand_node = pixelsand_ros.ros.entry:main",
        ],
    },
)
