"""ament_python package cdsm_ros: the cdsm_core science library plus the ROS 2 nodes.

The ROS 2 wheels are deliberately *not* in install_requires: on a machine with an
apt-installed Jazzy they would clash with the system rclpy.  `make venv` installs
them from PyPI (see README.md).
"""
import glob
import os

from setuptools import find_packages, setup

package_name = 'cdsm_ros'

# Executables that `ros2 run cdsm_ros <name>` finds: plain scripts installed into
# lib/cdsm_ros by data_files (they keep the executable bit), for pip and colcon alike.
node_scripts = sorted(glob.glob('scripts/*'))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=['cdsm_core', 'cdsm_core.*', 'cdsm_ros', 'cdsm_ros.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob.glob('config/*.yaml') + glob.glob('config/*.xml'))),
        # the CANopen bus configuration and its EDS files, kept together (relative paths)
        ('share/' + package_name + '/config/canopen', sorted(glob.glob('config/canopen/*'))),
        ('lib/' + package_name, node_scripts),
        ('share/' + package_name + '/launch', sorted(glob.glob('launch/*.launch.py'))),
        ('share/' + package_name, sorted(glob.glob('share/cdsm_ros/*.json') + glob.glob('share/cdsm_ros/*.rviz'))),
    ],
    install_requires=['numpy', 'scipy', 'pyyaml', 'matplotlib', 'rosbags', 'mcap', 'numba', 'daqp', 'canopen',
                      'python-can'],
    zip_safe=False,
    maintainer='cdsm developers',
    maintainer_email='cdsm@example.org',
    description='Robust adaptive control of cable-driven serial manipulators (Lou et al. 2021).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # estop / reset are served in cdsm_ros.ctl before anything heavy is imported (the
            # cdsm_core package's __init__ loads the robot model); the rest goes to cdsm_core.cli
            'cdsm = cdsm_ros.ctl:console',
        ],
    },
)
