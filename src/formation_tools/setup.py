from setuptools import find_packages, setup

package_name = 'formation_tools'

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
    description="The project's own stand-ins for the ros2 command line where the PyPI wheels have none",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'topics = formation_tools.programs.topics:main',
            'replay = formation_tools.programs.replay:main',
            'baginfo = formation_tools.programs.baginfo:main',
        ],
    },
)
