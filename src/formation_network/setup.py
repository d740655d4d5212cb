from setuptools import find_packages, setup

package_name = 'formation_network'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Formation control project',
    maintainer_email='formation@example.org',
    description='The range-filtering radio relay and the lockstep clock',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'range_relay = formation_network.relay_node:main',
            'lockstep_clock = formation_network.clock_node:main',
        ],
    },
)
