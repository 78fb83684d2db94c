"""ament_python package mcss_ros: ROS glue shared by every MCSS node (node framework, message conversions)."""
from setuptools import find_packages, setup

package_name = 'mcss_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MCSS team',
    maintainer_email='mcss@example.com',
    description='ROS glue shared by every MCSS node: node framework and message conversions.',
    license='Apache-2.0',
    extras_require={'test': ['pytest', 'hypothesis']},
)
