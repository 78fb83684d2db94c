"""ament_python package mcss_core: Pure-Python physical model of the MCSS: rig and scenario config, geometry and collision, arm kinematics, cable statics, stability, trajectories (no ROS imports)."""
from setuptools import find_packages, setup

package_name = 'mcss_core'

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
    description='Pure-Python physical model of the MCSS: rig and scenario config, geometry and collision, arm kinematics, cable statics, stability, trajectories (no ROS imports).',
    license='Apache-2.0',
    extras_require={'test': ['pytest', 'hypothesis']},
    entry_points={'console_scripts': [
        'generate_scenarios = mcss_core.generator:main',
    ]},
)
