"""ament_python package mcss_drivers: Motion-card and tension-sensor drivers (wire-protocol codec + transport + node), object and obstacle trackers, and the fake rig hardware emulator."""
from setuptools import find_packages, setup

package_name = 'mcss_drivers'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    include_package_data=True,
    package_data={package_name: ['data/**/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='MCSS team',
    maintainer_email='mcss@example.com',
    description='Motion-card and tension-sensor drivers (wire-protocol codec + transport + node), object and obstacle trackers, and the fake rig hardware emulator.',
    license='Apache-2.0',
    extras_require={'test': ['pytest', 'hypothesis']},
    entry_points={'console_scripts': [
        'motion_card_driver = mcss_drivers.nodes.motion_card_driver:main',
        'tension_sensor_driver = mcss_drivers.nodes.tension_sensor_driver:main',
        'object_tracker = mcss_drivers.nodes.object_tracker:main',
        'obstacle_tracker = mcss_drivers.nodes.obstacle_tracker:main',
        'fake_rig = mcss_drivers.fake.process:main',
        'drivers = mcss_drivers.nodes.container:main',
    ]},
)
