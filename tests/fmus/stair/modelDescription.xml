<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Stair" guid="{7b0b5a52-2f3c-4c6e-9a43-5f6d3f2c9a10}"
  description="Test FMU: counts seconds from 1 and ends the simulation itself at stop_at (fmi2Terminated)"
  generationTool="tailsitter-mrac tests" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Stair" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.2"/>
  <ModelVariables>
    <ScalarVariable name="counter" valueReference="1" causality="output" variability="discrete" initial="exact"
      description="1 + whole seconds"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="2" causality="output" variability="discrete" initial="exact"
      description="counter as a Real"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="stop_at" valueReference="3" causality="parameter" variability="fixed"
      description="the FMU ends the simulation at this time"><Real unit="s" start="9"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="1" dependencies=""/><Unknown index="2" dependencies=""/></Outputs>
  </ModelStructure>
</fmiModelDescription>
