"""ament_python build of climb_planner (also installable with pip; see README)."""

from setuptools import find_packages, setup

package_name = 'climb_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'benchmarks']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE']),
        ('share/' + package_name + '/config', ['config/climb_planner.yaml']),
        ('share/' + package_name + '/launch', ['launch/climb_planner.launch.py']),
    ],
    # Dependencies come from package.xml (rosdep / colcon) or from
    # requirements.txt (pip): setup.py pulls nothing from PyPI.
    install_requires=['setuptools'],
    # What `colcon test` looks for to run the suite with pytest (not installed by pip).
    extras_require={'test': ['pytest']},
    zip_safe=True,
    maintainer='climb_planner developers',
    maintainer_email='dev@climb-planner.local',
    description='Aircraft climb planner (Botelho sweep + Newton) as a ROS 2 service',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'climb_planner = climb_planner.cli:main',
            'climb_planner_node = climb_planner.ros.entry:node',
            'climb_planner_lifecycle_node = climb_planner.ros.entry:lifecycle_node',
        ],
    },
)
