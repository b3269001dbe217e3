"""Setup for the iwip_rise_ros ament_python package."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'iwip_rise_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools', 'numpy'],
    extras_require={'test': ['pytest', 'flake8', 'pydocstyle']},
    zip_safe=True,
    maintainer='iwip_rise_ros maintainers',
    maintainer_email='maintainers@iwip-rise-ros.invalid',
    description='Observer-based RISE + Levant differentiator control of the IWIP, ROS 2 Jazzy.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant = iwip_rise_ros.nodes.plant:main',
            'levant_differentiator = iwip_rise_ros.nodes.differentiator:main',
            'rise_controller = iwip_rise_ros.nodes.controller:main_rise',
            'smc_controller = iwip_rise_ros.nodes.controller:main_smc',
            'composed = iwip_rise_ros.nodes.composed:main',
            'bag_recorder = iwip_rise_ros.nodes.bag_recorder:main',
            'iwip = iwip_rise_ros.tools.cli:main',
        ],
    },
)
